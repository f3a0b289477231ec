//! `horde bake-vertex-anim`: an asset's clips baked as explicit vertex animation (every LOD,
//! through the CPU oracle) into a `.hva` file (format: `crate::bake::vertex_anim`).

use crate::anim::explicit::Quantize;
use crate::bake::vertex_anim::{self, VaOptions};
use crate::error::{usage, write_atomic, Result};
use crate::frame::SkinningMode;
use crate::passes::character::build_lods;
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;

pub struct BakeVaArgs {
    pub asset: String,
    pub clips: Vec<String>,
    pub fps: f32,
    pub quantize: u32,
    pub skinning: SkinningMode,
    pub out: PathBuf,
}

pub fn run(a: &BakeVaArgs) -> Result<()> {
    let quantize =
        Quantize::from_bits(a.quantize).ok_or_else(|| usage(format!("--quantize {}: must be 16 or 32", a.quantize)))?;
    if a.skinning == SkinningMode::Explicit {
        return Err(usage("--skinning explicit: a bake is skinned with lbs or dqs"));
    }
    if !vertex_anim::FPS_RANGE.contains(&a.fps) {
        return Err(usage(format!("--fps {}: must be 1 to 240", a.fps)));
    }
    let model = crate::runtime::load_asset(&a.asset)?;
    let o = VaOptions { fps: a.fps, quantize, clips: a.clips.clone(), skinning: a.skinning.skeletal() };
    let t0 = std::time::Instant::now();
    let lods = build_lods(&model, &crate::asset::lod::DEFAULT_LOD_RATIOS);
    let pb = ProgressBar::new(1);
    pb.set_style(
        ProgressStyle::with_template("bake {prefix} [{bar:30}] {pos}/{len} samples, {elapsed} elapsed, eta {eta}")
            .unwrap()
            .progress_chars("=> "),
    );
    pb.set_prefix(model.source.clone());
    let va = vertex_anim::bake_with(&model, &lods, &o, &mut |done, total| {
        pb.set_length(total as u64);
        pb.set_position(done as u64);
    })?;
    pb.finish_and_clear();
    let key = vertex_anim::fingerprint(&model, &lods, &o);
    let bytes = vertex_anim::to_bytes(&va, key, o.skinning);
    write_atomic(&a.out, &bytes)?;
    let samples: u32 = va.clips.iter().map(|c| c.frames + 1).sum();
    let names: Vec<&str> = va.clips.iter().map(|c| c.name.as_str()).collect();
    eprintln!(
        "baked {} entries ({}) of {}: {samples} samples x {:?} vertices per LOD, {}-bit, {:.1} MiB, in {:.2} s -> {}",
        va.clips.len(),
        names.join(", "),
        model.source,
        va.lod_vertices,
        quantize.bits(),
        bytes.len() as f64 / 1048576.0,
        t0.elapsed().as_secs_f64(),
        a.out.display()
    );
    Ok(())
}
