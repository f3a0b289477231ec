//! Layer masks: a weight in [0, 1] per skeleton node, so that one layer animates the legs and
//! another the torso (Quake 3's split of a model into legs, torso and head).
//!
//! A mask is defined by subtrees: every node under an `include` root (the root itself
//! included) gets `weight`, except the subtrees under an `exclude` root; the nearest listed
//! ancestor decides, so an include inside an exclude re-includes. An optional `falloff`
//! scales the weight by depth below the include root (`[0.3, 0.7, 1.0]`: the root 0.3, its
//! children 0.7, everything deeper 1.0), and `joints` sets single nodes to a value last.
//! The blend that reads masks is [`crate::anim::blend::sample_layered`].

use super::{Mask, Skeleton};
use serde::Deserialize;
use std::collections::BTreeMap;

/// A mask as written in a scene (`[crowd.masks]`) or a layers file.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MaskDef {
    /// Roots of the subtrees the mask covers (node names).
    #[serde(default)]
    pub include: Vec<String>,
    /// Roots of subtrees cut out of the included ones.
    #[serde(default)]
    pub exclude: Vec<String>,
    /// Weight of the included nodes (default 1).
    #[serde(default = "one")]
    pub weight: f32,
    /// Per depth below the include root, a factor on `weight`; the last one holds deeper.
    #[serde(default)]
    pub falloff: Vec<f32>,
    /// Single nodes set to a weight, after everything else.
    #[serde(default)]
    pub joints: BTreeMap<String, f32>,
}

fn one() -> f32 {
    1.0
}

/// Why a mask could not be built: an unknown node name or a weight outside [0, 1].
#[derive(Clone, Debug, PartialEq)]
pub enum MaskError {
    UnknownJoint(String),
    BadWeight(String),
}

impl std::fmt::Display for MaskError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            MaskError::UnknownJoint(n) => write!(f, "unknown joint {n:?}"),
            MaskError::BadWeight(w) => write!(f, "mask weight {w} is outside [0, 1]"),
        }
    }
}

fn check(w: f32, what: &str) -> Result<f32, MaskError> {
    if (0.0..=1.0).contains(&w) {
        Ok(w)
    } else {
        Err(MaskError::BadWeight(format!("{w} ({what})")))
    }
}

impl MaskDef {
    /// A mask over the subtrees of `include`, minus those of `exclude`, at weight 1.
    pub fn subtrees(include: &[&str], exclude: &[&str]) -> MaskDef {
        MaskDef {
            include: include.iter().map(|s| s.to_string()).collect(),
            exclude: exclude.iter().map(|s| s.to_string()).collect(),
            weight: 1.0,
            ..MaskDef::default()
        }
    }

    /// The per-node weights on `skel` (nodes are stored parents first).
    pub fn resolve(&self, skel: &Skeleton, name: &str) -> Result<Mask, MaskError> {
        let find = |n: &String| skel.find(n).ok_or_else(|| MaskError::UnknownJoint(n.clone()));
        let weight = check(self.weight, "weight")?;
        for f in &self.falloff {
            check(*f, "falloff")?;
        }
        // Per node: Some(depth below its include root) when included, None when not.
        let mut mark: Vec<Option<Option<usize>>> = vec![None; skel.nodes.len()];
        for n in &self.include {
            mark[find(n)? as usize] = Some(Some(0));
        }
        for n in &self.exclude {
            mark[find(n)? as usize] = Some(None);
        }
        let mut depth: Vec<Option<usize>> = vec![None; skel.nodes.len()];
        for (i, node) in skel.nodes.iter().enumerate() {
            depth[i] = match mark[i] {
                Some(d) => d,
                None => node.parent.and_then(|p| depth[p as usize].map(|d| d + 1)),
            };
        }
        let mut weights: Vec<f32> = depth
            .iter()
            .map(|d| match d {
                None => 0.0,
                Some(_) if self.falloff.is_empty() => weight,
                Some(d) => weight * self.falloff[(*d).min(self.falloff.len() - 1)],
            })
            .collect();
        for (n, w) in &self.joints {
            weights[find(n)? as usize] = check(*w, n)?;
        }
        Ok(Mask { name: name.to_string(), weights })
    }
}

/// The mask that covers every node at weight 1.
pub fn full(skel: &Skeleton) -> Mask {
    Mask { name: "full".into(), weights: vec![1.0; skel.nodes.len()] }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::asset::builtin::build_humanoid;

    #[test]
    fn subtrees_falloff_and_overrides() {
        let m = build_humanoid();
        let s = &m.skeleton;
        let def = MaskDef {
            include: vec!["spine".into()],
            exclude: vec!["neck".into()],
            falloff: vec![0.3, 0.7, 1.0],
            joints: [("hand.L".to_string(), 0.5)].into(),
            ..MaskDef::subtrees(&[], &[])
        };
        let mask = def.resolve(s, "upper").unwrap();
        let w = |n: &str| mask.weights[s.find(n).unwrap() as usize];
        assert_eq!((w("hips"), w("thigh.L"), w("root")), (0.0, 0.0, 0.0));
        assert_eq!((w("spine"), w("chest"), w("shoulder.R")), (0.3, 0.7, 1.0));
        assert_eq!((w("upper_arm.L"), w("hand.L"), w("hand.R")), (1.0, 0.5, 1.0));
        assert_eq!((w("neck"), w("head")), (0.0, 0.0));
        // An include inside an exclude re-includes.
        let re = MaskDef::subtrees(&["root"], &["neck"]);
        let re = MaskDef { include: vec!["root".into(), "head".into()], ..re }.resolve(s, "x").unwrap();
        assert_eq!(re.weights[s.find("neck").unwrap() as usize], 0.0);
        assert_eq!(re.weights[s.find("head").unwrap() as usize], 1.0);
    }

    #[test]
    fn unknown_joint_and_bad_weight_are_errors() {
        let m = build_humanoid();
        let e = MaskDef::subtrees(&["spine", "tail"], &[]).resolve(&m.skeleton, "x").unwrap_err();
        assert_eq!(e.to_string(), "unknown joint \"tail\"");
        let bad = MaskDef { weight: 1.5, ..MaskDef::subtrees(&["spine"], &[]) };
        assert!(bad.resolve(&m.skeleton, "x").unwrap_err().to_string().contains("outside [0, 1]"));
    }
}
