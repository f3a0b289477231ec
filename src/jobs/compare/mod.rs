//! `horde compare`: render variants of one scene side by side, as a labelled grid PNG (and a
//! difference image where it helps), to look at what a technique changes.
//!
//! Every experiment is a function from a shared Vulkan context and a cell size to an
//! [`Experiment`]: the composed image, an optional difference image, the caption text, and
//! the raw variant images (for tests). `horde compare all` renders every one and writes an
//! index.html beside them.

pub mod experiments;
pub mod face;
pub mod grid;
pub mod html;
pub mod impostor;
pub mod interp;
pub mod layers;
pub mod morph;
pub mod retarget;
mod shoot;
pub mod skinning;
pub mod sticks;
pub mod visemes;

use super::{close_context, open_context, parse_size, GpuArgs};
use crate::error::{usage, write_atomic, write_png, Error, Result};
use crate::gpu::Context;
use image::RgbaImage;
use std::path::{Path, PathBuf};
use std::sync::Arc;

pub struct CompareArgs {
    /// An experiment name from [`EXPERIMENTS`], or "all".
    pub experiment: String,
    pub out: PathBuf,
    /// Cell size WIDTHxHEIGHT.
    pub size: String,
    pub gpu: GpuArgs,
}

/// One experiment: name, one-line summary, and the function that renders it.
pub struct ExperimentDef {
    pub name: &'static str,
    pub summary: &'static str,
    pub run: fn(&Arc<Context>, u32, u32) -> Result<Experiment>,
}

/// Every registered experiment, in the order `all` renders them.
pub const EXPERIMENTS: &[ExperimentDef] = &[
    ExperimentDef {
        name: "lighting",
        summary: "per-vertex (Gouraud) vs per-pixel shading of the humanoid, close up",
        run: experiments::lighting,
    },
    ExperimentDef {
        name: "normal-map",
        summary: "low mesh without / with its baked normal map vs the 1.1M-triangle source mesh",
        run: experiments::normal_map,
    },
    ExperimentDef {
        name: "interpolation",
        summary: "slerp (GPU) vs component-wise matrix lerp vs nlerp of a 150-degree arm swing",
        run: experiments::interpolation,
    },
    ExperimentDef {
        name: "long-arc",
        summary: "slerp on the short arc vs the long arc between keys with dot < 0",
        run: experiments::long_arc,
    },
    ExperimentDef { name: "lod", summary: "LOD0..LOD3 side by side, and a crowd tinted by LOD", run: experiments::lod },
    ExperimentDef {
        name: "impostor",
        summary: "a far crowd as LOD3 meshes vs animated impostors, and one instance at the switch size, with differences",
        run: impostor::impostor,
    },
    ExperimentDef {
        name: "ik",
        summary: "a group on a hillside with foot IK off (floating/sinking feet) and on",
        run: experiments::ik,
    },
    ExperimentDef {
        name: "ccd",
        summary: "CCD vs two-bone vs FABRIK reaching one target with the left arm",
        run: experiments::ccd,
    },
    ExperimentDef {
        name: "skinning",
        summary: "LBS vs dual quaternions vs explicit playback on a twisted cylinder and a forearm twisted 150 degrees",
        run: skinning::skinning,
    },
    ExperimentDef {
        name: "explicit",
        summary: "explicit vertex keyframes at 30, 10 and 5 samples/s against the skeletal pose on a fast swing",
        run: skinning::explicit,
    },
    ExperimentDef {
        name: "layers",
        summary:
            "full-body aim while moving (skating) vs walk on lower + aim on upper vs + additive lean, over one stride",
        run: layers::layers,
    },
    ExperimentDef {
        name: "additive",
        summary: "an additive lean on the idle pose at weights 0, 0.5 and 1",
        run: layers::additive,
    },
    ExperimentDef {
        name: "props",
        summary:
            "props at sockets: the built-in with a rifle, hat, backpack, box and sword; CesiumMan with a sword and hat",
        run: layers::props,
    },
    ExperimentDef {
        name: "variety",
        summary: "the same 16 agents with per-agent colours (skin, shirt, trousers, hair) and heights off and on",
        run: layers::variety,
    },
    ExperimentDef {
        name: "retarget",
        summary: "CMU walk, CMU hop and the built-in's run onto CesiumMan, the built-in and Gobot: naive vs adjusted vs + cleanup, over one stride",
        run: retarget::retarget,
    },
    ExperimentDef {
        name: "face",
        summary: "the built-in face close up: every muscle unit at weight 1, then the expressions of data/face.toml",
        run: face::face,
    },
    ExperimentDef {
        name: "morph",
        summary: "the GPU morph stage vs the oracle on AnimatedMorphCube and the built-in face, with the difference",
        run: morph::morph,
    },
    ExperimentDef {
        name: "visemes",
        summary: "the 15 visemes on the built-in face, then the frames of a spoken word (\"spoon\") at 12 fps with phoneme and viseme",
        run: visemes::visemes,
    },
];

/// One variant as rendered, before composition.
#[derive(Clone, Debug)]
pub struct Variant {
    pub label: String,
    pub image: RgbaImage,
    pub triangles: Option<u64>,
    /// GPU milliseconds of the draw pass, and of the whole frame (sum of the passes).
    pub draw_ms: Option<f64>,
    pub frame_ms: Option<f64>,
    /// The second caption line.
    pub figures: String,
}

/// A rendered experiment.
#[derive(Clone, Debug)]
pub struct Experiment {
    pub name: &'static str,
    pub image: RgbaImage,
    /// The labelled difference image, written as NAME-diff.png.
    pub diff: Option<RgbaImage>,
    /// What the image shows and what to look at (plain text, for index.html).
    pub caption: String,
    pub variants: Vec<Variant>,
}

pub fn find(name: &str) -> Option<&'static ExperimentDef> {
    EXPERIMENTS.iter().find(|e| e.name == name)
}

fn names() -> String {
    EXPERIMENTS.iter().map(|e| e.name).collect::<Vec<_>>().join(", ")
}

/// Render experiments into memory (nothing written).
pub fn render(ctx: &Arc<Context>, which: &[&'static ExperimentDef], w: u32, h: u32) -> Result<Vec<Experiment>> {
    let mut out = Vec::new();
    for e in which {
        let t0 = std::time::Instant::now();
        eprintln!("compare {}: {}", e.name, e.summary);
        let x = (e.run)(ctx, w, h)?;
        eprintln!("compare {}: done in {:.1} s", e.name, t0.elapsed().as_secs_f64());
        out.push(x);
    }
    Ok(out)
}

/// Write each experiment's PNGs (and for several, index.html) into `dir`, creating it.
pub fn write(dir: &Path, exps: &[Experiment], index: bool) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::Output { path: dir.to_path_buf(), msg: e.to_string() })?;
    for x in exps {
        write_png(&dir.join(format!("{}.png", x.name)), &x.image)?;
        if let Some(d) = &x.diff {
            write_png(&dir.join(format!("{}-diff.png", x.name)), d)?;
        }
    }
    if index {
        write_atomic(&dir.join("index.html"), html::index(exps).as_bytes())?;
    }
    Ok(())
}

pub fn run(a: &CompareArgs) -> Result<()> {
    let (w, h) = parse_size(&a.size)?;
    if w > 4096 || h > 4096 {
        return Err(usage(format!("--size {}: a cell may be at most 4096x4096", a.size)));
    }
    let all = a.experiment == "all";
    let which: Vec<&'static ExperimentDef> = if all {
        EXPERIMENTS.iter().collect()
    } else {
        vec![find(&a.experiment)
            .ok_or_else(|| usage(format!("no experiment '{}'; experiments: {}, or all", a.experiment, names())))?]
    };
    let ctx = open_context(&a.gpu)?;
    let exps = render(&ctx, &which, w, h);
    close_context(ctx)?;
    write(&a.out, &exps?, all)?;
    eprintln!("compare: wrote {}", a.out.display());
    Ok(())
}
