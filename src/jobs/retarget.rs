//! `horde retarget SOURCE TARGET --out OUT.glb`: the source's clips played on the target
//! skeleton (crate::retarget), written as the target model with the new clips added, named
//! `<source clip>@<source file>`; with `--report` the metrics of the naive, adjusted and
//! adjusted + cleanup retargets of each clip.

use crate::asset::rig::{self, RigMap};
use crate::asset::{LoadOptions, Model, Transform};
use crate::error::{usage, write_atomic, Result};
use crate::retarget::{self, contacts, metrics, Mode, Plan, Rigged};
use serde::Serialize;
use std::path::{Path, PathBuf};

pub struct RetargetArgs {
    pub source: String,
    pub target: String,
    /// One clip of the source (name or index); all when None.
    pub clip: Option<String>,
    pub rig_source: Option<PathBuf>,
    pub rig_target: Option<PathBuf>,
    pub cleanup: bool,
    pub out: PathBuf,
    pub report: Option<PathBuf>,
    pub load: LoadOptions,
}

#[derive(Serialize)]
pub struct VariantReport {
    pub variant: &'static str,
    #[serde(flatten)]
    pub metrics: metrics::Metrics,
}

#[derive(Serialize)]
pub struct ClipReport {
    pub clip: String,
    pub name: String,
    pub duration: f32,
    pub samples: usize,
    /// Leg-length ratio target / source.
    pub leg_ratio: f32,
    pub variants: Vec<VariantReport>,
}

#[derive(Serialize)]
pub struct Report {
    pub source: String,
    pub target: String,
    pub cleanup: bool,
    pub clips: Vec<ClipReport>,
}

/// A model and its humanoid mapping (an error if it is not one).
pub fn rigged(source: &str, rig_file: Option<&Path>, load: &LoadOptions) -> Result<(Model, RigMap)> {
    let model = crate::runtime::load_asset_with(source, load)?;
    let map = rig::map_with(&model, rig_file)?.require_humanoid(&model)?;
    Ok((model, map))
}

/// One retarget of one clip as `--report` measures it: the variant's name, the target poses
/// at the sample times, and their metrics.
pub struct RetargetVariant {
    pub variant: &'static str,
    pub frames: Vec<Vec<Transform>>,
    pub metrics: metrics::Metrics,
}

/// The naive, adjusted and adjusted + cleanup retargets of one clip at `times`
/// ([`retarget::sample_times`] of its duration), with their metrics.
pub fn retarget_variants(source: &Rigged, clip: usize, target: &Rigged, times: &[f32]) -> Vec<RetargetVariant> {
    let plan = Plan::new(source, target);
    let c = contacts::detect(source, clip, times);
    let mut out = Vec::new();
    for (variant, mode, clean) in
        [("naive", Mode::Naive, false), ("adjusted", Mode::Adjusted, false), ("adjusted+cleanup", Mode::Adjusted, true)]
    {
        let mut frames = retarget::retarget_frames(source, clip, target, mode, times);
        if clean {
            contacts::plant(target, &plan, &c, times, &mut frames);
        }
        let metrics = metrics::measure(source, clip, target, &plan, &c, times, &frames);
        out.push(RetargetVariant { variant, frames, metrics });
    }
    out
}

/// The metrics of naive, adjusted and adjusted + cleanup retargets of one clip.
pub fn measure_variants(source: &Rigged, clip: usize, target: &Rigged) -> Vec<VariantReport> {
    let times = retarget::sample_times(source.model.clips[clip].duration);
    retarget_variants(source, clip, target, &times)
        .into_iter()
        .map(|v| VariantReport { variant: v.variant, metrics: v.metrics })
        .collect()
}

/// The table `--report` prints.
pub fn format_report(r: &Report) -> String {
    use std::fmt::Write as _;
    let mut s = format!("retarget {} -> {}\n", r.source, r.target);
    let _ = writeln!(
        s,
        "{:<28} {:<17} {:>9} {:>9} {:>10} {:>10} {:>10} {:>11}",
        "clip", "variant", "slide med", "slide p95", "bone len", "path mean", "path p95", "penetration"
    );
    for c in &r.clips {
        for v in &c.variants {
            let m = &v.metrics;
            let _ = writeln!(
                s,
                "{:<28} {:<17} {:>9.3} {:>9.3} {:>10.1e} {:>10.3} {:>10.3} {:>11.3}",
                c.clip,
                v.variant,
                m.sliding_median,
                m.sliding_p95,
                m.bone_length_error,
                m.effector_error_mean,
                m.effector_error_p95,
                m.penetration
            );
        }
    }
    s += "sliding in target units/s during source contacts; bone length, path and penetration as fractions of the target's leg length\n";
    s
}

pub fn run(a: &RetargetArgs) -> Result<()> {
    if a.out.extension().is_none_or(|e| !e.eq_ignore_ascii_case("glb")) {
        return Err(usage(format!("--out {}: retarget writes a binary glTF (.glb)", a.out.display())));
    }
    let (smodel, smap) = rigged(&a.source, a.rig_source.as_deref(), &a.load)?;
    let (tmodel, tmap) = rigged(&a.target, a.rig_target.as_deref(), &a.load)?;
    if smodel.clips.is_empty() {
        return Err(usage(format!("{}: has no clips to retarget", a.source)));
    }
    let clips: Vec<usize> = match &a.clip {
        Some(c) => vec![smodel
            .find_clip(c)
            .ok_or_else(|| usage(format!("{}: no clip '{c}' (it has {})", a.source, clip_list(&smodel))))?],
        None => (0..smodel.clips.len()).collect(),
    };
    let file = Path::new(&a.source).file_name().map_or(a.source.clone(), |f| f.to_string_lossy().into_owned());
    let source = Rigged { model: &smodel, map: &smap };
    let target = Rigged { model: &tmodel, map: &tmap };
    let mut out = tmodel.clone();
    let mut report =
        Report { source: a.source.clone(), target: a.target.clone(), cleanup: a.cleanup, clips: Vec::new() };
    for &ci in &clips {
        let label = smodel.clips[ci].label(ci);
        let name = format!("{label}@{file}");
        if out.clips.iter().any(|c| c.name.as_deref() == Some(&name)) {
            return Err(usage(format!("{}: already has a clip named '{name}'", a.target)));
        }
        out.clips.push(retarget::retarget_clip(&source, ci, &target, Mode::Adjusted, a.cleanup, name.clone()));
        if a.report.is_some() {
            let times = retarget::sample_times(smodel.clips[ci].duration);
            report.clips.push(ClipReport {
                clip: label,
                name,
                duration: smodel.clips[ci].duration,
                samples: times.len(),
                leg_ratio: Plan::new(&source, &target).k,
                variants: measure_variants(&source, ci, &target),
            });
        }
    }
    out.validate()?;
    let bytes = crate::asset::export::to_glb_bytes(&out);
    write_atomic(&a.out, &bytes)?;
    eprintln!(
        "{} clip{} of {} onto {} -> {}",
        clips.len(),
        if clips.len() == 1 { "" } else { "s" },
        a.source,
        a.target,
        a.out.display()
    );
    if let Some(path) = &a.report {
        print!("{}", format_report(&report));
        let json = serde_json::to_vec_pretty(&report).map_err(|e| usage(e.to_string()))?;
        write_atomic(path, &json)?;
    }
    Ok(())
}

fn clip_list(m: &Model) -> String {
    let names: Vec<String> = m.clips.iter().enumerate().map(|(i, c)| c.label(i)).collect();
    if names.is_empty() {
        "none".into()
    } else {
        names.join(", ")
    }
}
