//! The lip-sync clip (per-channel weights at key times), its JSON form, and the `--map` file
//! that renames the face units to another model's morph targets.

use super::{err, unit_index, LipsyncError, Result, VisemeKey, UNITS};
use std::collections::BTreeMap;

/// Weight channels sampled at shared key times; linear interpolation between keys.
#[derive(Clone, Debug, PartialEq)]
pub struct Clip {
    /// Channel names: the face units, or the mapped target names.
    pub names: Vec<String>,
    /// Ascending key times in seconds, from 0 to `duration`.
    pub times: Vec<f64>,
    /// One row per key time, one weight per name.
    pub weights: Vec<Vec<f32>>,
    pub duration: f64,
    /// The frame rate the keys were sampled at (closure edges add keys between frames).
    pub fps: f64,
    /// The viseme keys the weights came from (empty for the amplitude fallback).
    pub visemes: Vec<VisemeKey>,
    /// Where the timing came from, e.g. "espeak-ng", a file name, or the fallback.
    pub source: String,
}

/// The JSON schema's identifier, written as `"format"`.
pub const FORMAT: &str = "horde-lipsync/1";

impl Clip {
    /// The weight of channel `name` at key `k`.
    pub fn weight(&self, name: &str, k: usize) -> Option<f32> {
        let c = self.names.iter().position(|n| n == name)?;
        self.weights.get(k).map(|row| row[c])
    }

    /// The clip as JSON (schema in the README, "Lip-sync clip JSON").
    pub fn to_json(&self) -> Vec<u8> {
        let visemes: Vec<serde_json::Value> = self
            .visemes
            .iter()
            .map(|k| {
                serde_json::json!({
                    "start": k.start, "end": k.end, "viseme": k.viseme.name(), "phonemes": k.phonemes,
                })
            })
            .collect();
        let v = serde_json::json!({
            "format": FORMAT,
            "source": self.source,
            "duration": self.duration,
            "fps": self.fps,
            "names": self.names,
            "times": self.times,
            "weights": self.weights,
            "visemes": visemes,
        });
        let mut s = serde_json::to_string_pretty(&v).expect("JSON of plain values");
        s.push('\n');
        s.into_bytes()
    }
}

/// `--map FILE`: which morph target of another model each face unit drives.
#[derive(Clone, Debug, PartialEq)]
pub struct UnitMap {
    /// (unit index, target name), in the order of [`UNITS`].
    pub pairs: Vec<(usize, String)>,
}

impl UnitMap {
    /// Parse a map file: a `[targets]` table of `unit = "target name"`. Units left out are
    /// not written; units sharing a target add up (clamped to 1).
    pub fn parse(text: &str, file: &str) -> Result<UnitMap> {
        #[derive(serde::Deserialize)]
        #[serde(deny_unknown_fields)]
        struct Raw {
            targets: BTreeMap<String, String>,
        }
        let raw: Raw =
            toml::from_str(text).map_err(|e| LipsyncError(format!("{file}: {}", e.message().replace('\n', " "))))?;
        let mut pairs = Vec::new();
        for (unit, target) in raw.targets {
            let u = unit_index(&unit).ok_or_else(|| {
                LipsyncError(format!("{file}: [targets] '{unit}' is not a face unit (known: {})", UNITS.join(", ")))
            })?;
            if target.trim().is_empty() {
                return err(format!("{file}: [targets] '{unit}' maps to an empty target name"));
            }
            pairs.push((u, target));
        }
        if pairs.is_empty() {
            return err(format!("{file}: [targets] maps no units"));
        }
        pairs.sort();
        Ok(UnitMap { pairs })
    }

    pub fn load(path: &std::path::Path) -> Result<UnitMap> {
        let text = std::fs::read_to_string(path).map_err(|e| LipsyncError(format!("{}: {e}", path.display())))?;
        UnitMap::parse(&text, &path.display().to_string())
    }

    /// `clip` (channels named as [`UNITS`]) with its channels renamed and summed by the map.
    pub fn apply(&self, clip: &Clip) -> Clip {
        let mut names: Vec<String> = Vec::new();
        let mut slot = Vec::new();
        for (u, target) in &self.pairs {
            let src = clip.names.iter().position(|n| n == UNITS[*u]);
            let dst = names.iter().position(|n| n == target).unwrap_or_else(|| {
                names.push(target.clone());
                names.len() - 1
            });
            if let Some(src) = src {
                slot.push((src, dst));
            }
        }
        let weights = clip
            .weights
            .iter()
            .map(|row| {
                let mut out = vec![0.0f32; names.len()];
                for &(s, d) in &slot {
                    out[d] += row[s];
                }
                out.iter_mut().for_each(|w| *w = w.min(1.0));
                out
            })
            .collect();
        Clip { names, weights, ..clip.clone() }
    }
}
