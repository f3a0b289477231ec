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

    /// The weights at time `t` (seconds, clamped to the clip), linear between keys, one per
    /// name, into `out`.
    pub fn sample(&self, t: f64, out: &mut Vec<f32>) {
        out.clear();
        out.resize(self.names.len(), 0.0);
        let Some(last) = self.times.len().checked_sub(1) else { return };
        let k = self.times.partition_point(|&x| x <= t);
        let (a, b) = match k {
            0 => (0, 0),
            k if k > last => (last, last),
            k => (k - 1, k),
        };
        let span = self.times[b] - self.times[a];
        let f = if span > 0.0 { ((t - self.times[a]) / span).clamp(0.0, 1.0) as f32 } else { 0.0 };
        for (o, (x, y)) in out.iter_mut().zip(self.weights[a].iter().zip(&self.weights[b])) {
            *o = x + (y - x) * f;
        }
    }

    /// A clip from its JSON form ([`Clip::to_json`]); `file` names it in errors. The viseme
    /// keys are not read back (they are for people and `compare`).
    pub fn from_json(bytes: &[u8], file: &str) -> Result<Clip> {
        let v: serde_json::Value =
            serde_json::from_slice(bytes).map_err(|e| LipsyncError(format!("{file}: not JSON ({e})")))?;
        if v["format"] != FORMAT {
            return err(format!("{file}: \"format\" is {}, expected \"{FORMAT}\"", v["format"]));
        }
        let num = |key: &str| -> Result<f64> {
            v[key]
                .as_f64()
                .filter(|x| x.is_finite())
                .ok_or_else(|| LipsyncError(format!("{file}: \"{key}\" must be a finite number")))
        };
        let (duration, fps) = (num("duration")?, num("fps")?);
        let names: Vec<String> = v["names"]
            .as_array()
            .and_then(|a| a.iter().map(|n| n.as_str().map(String::from)).collect())
            .ok_or_else(|| LipsyncError(format!("{file}: \"names\" must be a list of strings")))?;
        let times: Vec<f64> = v["times"]
            .as_array()
            .and_then(|a| a.iter().map(|t| t.as_f64().filter(|x| x.is_finite())).collect())
            .ok_or_else(|| LipsyncError(format!("{file}: \"times\" must be a list of finite numbers")))?;
        if times.windows(2).any(|w| w[1] < w[0]) {
            return err(format!("{file}: \"times\" must ascend"));
        }
        let rows =
            v["weights"].as_array().ok_or_else(|| LipsyncError(format!("{file}: \"weights\" must be a list")))?;
        if rows.len() != times.len() {
            return err(format!("{file}: {} rows of \"weights\" for {} \"times\"", rows.len(), times.len()));
        }
        let mut weights = Vec::with_capacity(rows.len());
        for (k, row) in rows.iter().enumerate() {
            let r: Option<Vec<f32>> = row
                .as_array()
                .and_then(|a| a.iter().map(|w| w.as_f64().filter(|x| x.is_finite()).map(|x| x as f32)).collect());
            match r {
                Some(r) if r.len() == names.len() => weights.push(r),
                _ => return err(format!("{file}: weights row {k} must hold {} finite numbers", names.len())),
            }
        }
        if !(duration >= 0.0 && fps > 0.0) {
            return err(format!("{file}: \"duration\" must be >= 0 and \"fps\" > 0"));
        }
        let source = v["source"].as_str().unwrap_or(file).to_string();
        Ok(Clip { names, times, weights, duration, fps, visemes: Vec::new(), source })
    }

    /// [`Clip::from_json`] of a file.
    pub fn load(path: &std::path::Path) -> Result<Clip> {
        let bytes = std::fs::read(path).map_err(|e| LipsyncError(format!("{}: {e}", path.display())))?;
        Clip::from_json(&bytes, &path.display().to_string())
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
