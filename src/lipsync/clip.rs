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

/// The frames at `fps` that `duration` seconds take: one at every k / fps from 0 up to and
/// including `duration` (a microsecond of slack, so 0.5 s at 12 fps is 7 frames, not 6).
pub fn frame_count(duration: f64, fps: f64) -> u32 {
    ((duration * fps + 1e-6).floor().max(0.0) as u32).saturating_add(1)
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

impl Clip {
    /// Read a clip written by [`Clip::to_json`] (the README's "Lip-sync clip JSON"); `file`
    /// names it in errors. Checked: the format, names (none empty, none twice), times
    /// (finite, ascending, from 0 or later), one row of finite weights per time and one weight
    /// per name, a finite duration and fps > 0. `visemes` may be left out.
    pub fn from_json(bytes: &[u8], file: &str) -> Result<Clip> {
        #[derive(serde::Deserialize)]
        struct RawKey {
            start: f64,
            end: f64,
            viseme: String,
            #[serde(default)]
            phonemes: String,
        }
        #[derive(serde::Deserialize)]
        struct Raw {
            format: String,
            #[serde(default)]
            source: String,
            duration: f64,
            fps: f64,
            names: Vec<String>,
            times: Vec<f64>,
            weights: Vec<Vec<f32>>,
            #[serde(default)]
            visemes: Vec<RawKey>,
        }
        let raw: Raw = serde_json::from_slice(bytes)
            .map_err(|e| LipsyncError(format!("{file}: not a lip-sync clip ({FORMAT} JSON): {e}")))?;
        if raw.format != FORMAT {
            return err(format!("{file}: format '{}', expected '{FORMAT}'", raw.format));
        }
        if raw.names.is_empty() {
            return err(format!("{file}: \"names\" is empty: a clip needs at least one channel"));
        }
        for (i, n) in raw.names.iter().enumerate() {
            if n.trim().is_empty() {
                return err(format!("{file}: names[{i}] is empty"));
            }
            if raw.names[..i].contains(n) {
                return err(format!("{file}: channel '{n}' is named twice"));
            }
        }
        if raw.times.is_empty() {
            return err(format!("{file}: \"times\" is empty: a clip needs at least one key"));
        }
        if let Some(i) = raw.times.iter().position(|t| !(t.is_finite() && *t >= 0.0)) {
            return err(format!("{file}: times[{i}] = {}: must be finite and >= 0", raw.times[i]));
        }
        if let Some(i) = raw.times.windows(2).position(|w| w[1] <= w[0]) {
            return err(format!(
                "{file}: times[{}] = {} is not after times[{i}] = {}",
                i + 1,
                raw.times[i + 1],
                raw.times[i]
            ));
        }
        if raw.weights.len() != raw.times.len() {
            return err(format!("{file}: {} weight rows for {} times", raw.weights.len(), raw.times.len()));
        }
        for (k, row) in raw.weights.iter().enumerate() {
            if row.len() != raw.names.len() {
                return err(format!("{file}: weights[{k}] has {} values for {} names", row.len(), raw.names.len()));
            }
            if let Some(c) = row.iter().position(|w| !w.is_finite()) {
                return err(format!("{file}: weights[{k}][{c}] ({}) is not finite", raw.names[c]));
            }
        }
        if !(raw.duration.is_finite() && raw.duration >= 0.0) {
            return err(format!("{file}: duration {} must be finite and >= 0", raw.duration));
        }
        if !(raw.fps.is_finite() && raw.fps > 0.0) {
            return err(format!("{file}: fps {} must be finite and > 0", raw.fps));
        }
        let visemes = raw
            .visemes
            .into_iter()
            .enumerate()
            .map(|(i, k)| {
                let viseme = super::Viseme::parse(&k.viseme)
                    .ok_or_else(|| LipsyncError(format!("{file}: visemes[{i}]: '{}' is not a viseme", k.viseme)))?;
                if !(k.start.is_finite() && k.end.is_finite() && k.start <= k.end) {
                    return err(format!("{file}: visemes[{i}]: start {} and end {} out of order", k.start, k.end));
                }
                Ok(VisemeKey { start: k.start, end: k.end, viseme, phonemes: k.phonemes })
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(Clip {
            names: raw.names,
            times: raw.times,
            weights: raw.weights,
            duration: raw.duration,
            fps: raw.fps,
            visemes,
            source: raw.source,
        })
    }

    /// [`Clip::from_json`] of a file.
    pub fn load(path: &std::path::Path) -> Result<Clip> {
        let bytes = std::fs::read(path).map_err(|e| LipsyncError(format!("{}: {e}", path.display())))?;
        Clip::from_json(&bytes, &path.display().to_string())
    }

    /// Every channel's weight at `t` seconds: linear between the keys around it, the first
    /// key's before the first, the last key's after the last.
    pub fn sample(&self, t: f64) -> Vec<f32> {
        let k = self.times.partition_point(|&x| x <= t);
        if k == 0 {
            return self.weights[0].clone();
        }
        if k == self.times.len() {
            return self.weights[k - 1].clone();
        }
        let (t0, t1) = (self.times[k - 1], self.times[k]);
        let s = ((t - t0) / (t1 - t0)) as f32;
        self.weights[k - 1].iter().zip(&self.weights[k]).map(|(a, b)| a + (b - a) * s).collect()
    }

    /// The viseme key that holds at `t` (the last one starting at or before it), if any.
    pub fn viseme_at(&self, t: f64) -> Option<&VisemeKey> {
        let k = self.visemes.partition_point(|v| v.start <= t);
        self.visemes.get(k.checked_sub(1)?)
    }
}
