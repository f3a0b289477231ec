//! `horde rig ASSET [--rig FILE] [--json OUT]`: the humanoid mapping horde finds for a
//! skeleton (asset::rig), its confidence and checks, and what is missing.

use crate::asset::rig::{self, RigMap, BONES, REQUIRED};
use crate::asset::{LoadOptions, Model};
use crate::error::{usage, write_atomic, Result};
use serde::Serialize;
use std::fmt::Write as _;
use std::path::PathBuf;

pub struct RigArgs {
    pub asset: String,
    /// An override file (asset::rig::apply_overrides).
    pub rig: Option<PathBuf>,
    /// Write the mapping as JSON here (`-`: standard output) instead of the text table.
    pub json: Option<PathBuf>,
    pub load: LoadOptions,
}

#[derive(Serialize)]
struct BoneOut {
    bone: &'static str,
    required: bool,
    /// The node's name and index in the file (null when unmapped).
    node: Option<String>,
    node_index: Option<usize>,
    how: Option<rig::How>,
}

#[derive(Serialize)]
struct RigOut<'a> {
    asset: String,
    humanoid: bool,
    /// Why not, when it is not.
    reason: Option<String>,
    bones: Vec<BoneOut>,
    missing_required: Vec<&'static str>,
    missing_optional: Vec<&'static str>,
    #[serde(flatten)]
    map: &'a RigMap,
}

fn bones(model: &Model, map: &RigMap) -> Vec<BoneOut> {
    (0..BONES.len())
        .map(|b| BoneOut {
            bone: BONES[b],
            required: REQUIRED.contains(&b),
            node: map.get(b).map(|n| model.skeleton.nodes[n as usize].name.clone()),
            node_index: map.get(b).map(|n| model.skeleton.nodes[n as usize].source_node),
            how: map.how[b],
        })
        .collect()
}

/// The mapping as the text table `horde rig` prints.
pub fn describe(model: &Model, map: &RigMap) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "{}", model.source);
    match map.not_humanoid_reason() {
        None => {
            let _ = writeln!(s, "humanoid, confidence {:.2}", map.confidence);
        }
        Some(r) => {
            let _ = writeln!(s, "{r} (confidence {:.2})", map.confidence);
        }
    }
    for b in bones(model, map) {
        let node = match (&b.node, b.node_index, b.how) {
            (Some(n), Some(i), Some(h)) => format!("{n} (node {i}, by {})", format!("{h:?}").to_lowercase()),
            _ => "-".into(),
        };
        let req = if b.required { "*" } else { " " };
        let _ = writeln!(s, "  {req} {:<12} {node}", b.bone);
    }
    let _ = writeln!(s, "  (* required)");
    for c in &map.checks {
        let _ = writeln!(s, "check {}: {} ({})", c.name, if c.ok { "ok" } else { "FAILED" }, c.detail);
    }
    let f = map.forward;
    let _ = writeln!(
        s,
        "forward ({:.2}, {:.2}, {:.2}), up +Y; hip height {:.3}, leg length {:.3} (model units)",
        f[0], f[1], f[2], map.hip_height, map.leg_length
    );
    let (mr, mo) = (map.missing_required(), map.missing_optional());
    let _ = writeln!(s, "missing required: {}", if mr.is_empty() { "none".into() } else { mr.join(", ") });
    let _ = writeln!(s, "missing optional: {}", if mo.is_empty() { "none".into() } else { mo.join(", ") });
    s
}

pub fn run(a: &RigArgs) -> Result<()> {
    let model = crate::runtime::load_asset_with(&a.asset, &a.load)?;
    let map = rig::map_with(&model, a.rig.as_deref())?;
    match &a.json {
        None => print!("{}", describe(&model, &map)),
        Some(path) => {
            let out = RigOut {
                asset: model.source.clone(),
                humanoid: map.is_humanoid(),
                reason: map.not_humanoid_reason(),
                bones: bones(&model, &map),
                missing_required: map.missing_required(),
                missing_optional: map.missing_optional(),
                map: &map,
            };
            let json = serde_json::to_vec_pretty(&out).map_err(|e| usage(e.to_string()))?;
            if path.as_os_str() == "-" {
                println!("{}", String::from_utf8_lossy(&json));
            } else {
                write_atomic(path, &json)?;
            }
        }
    }
    // The table (or JSON) is the answer either way; a model that is not a humanoid is an error.
    match map.not_humanoid_reason() {
        Some(r) => Err(usage(format!("{}: {r}", model.source))),
        None => Ok(()),
    }
}
