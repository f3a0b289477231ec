//! Visemes to muscle-unit weights, with coarticulation, sampled into a clip.
//!
//! The model (parameters in `data/lipsync/units.toml`, `[coarticulation]`):
//! 1. Overlap. Each viseme key has an influence that rises linearly from 0 at
//!    `start - attack` to 1 at `start`, stays 1 until `end`, and falls to 0 at
//!    `end + release`. The unit weights at time t are the influence-weighted average of the
//!    keys' unit targets (the keys cover the whole clip, so some key always has influence 1).
//! 2. Anticipated rounding. For a key whose viseme is in `rounded`, each unit of
//!    `rounding_units` is at least its target times an envelope that rises from 0 at
//!    `start - anticipate` to 1 at `start` (then holds and releases as in 1). With
//!    `anticipate` > `attack`, the lips start rounding before the vowel's ordinary attack.
//! 3. Bilabial closure. For a key whose viseme is in `closure`, every unit of `closure_zero`
//!    is multiplied by (1 - c(t)), c rising linearly from 0 at the key's start to 1 at the
//!    start of its core (the middle `closure_core` fraction of the key), 1 in the core, and
//!    back to 0 at its end: in the core those units are exactly 0 and the lips meet.
//!
//! Weights end clamped to [0, 1]. The clip samples every frame (k / fps), the end of the clip,
//! and each closure core's two edges (so a closure shorter than a frame still reaches 0 in
//! the keys a renderer interpolates between).

use super::clip::Clip;
use super::{err, unit_index, LipsyncError, Result, UnitWeights, Viseme, VisemeKey, UNITS};
use std::collections::BTreeMap;

/// The coarticulation parameters and each viseme's unit targets.
#[derive(Clone, Debug, PartialEq)]
pub struct Coarticulation {
    pub attack: f64,
    pub release: f64,
    pub anticipate: f64,
    pub rounded: Vec<Viseme>,
    pub rounding_units: Vec<usize>,
    pub closure: Vec<Viseme>,
    pub closure_core: f64,
    pub closure_zero: Vec<usize>,
    /// Unit targets per viseme, indexed by `Viseme as usize`.
    pub targets: [UnitWeights; 15],
}

/// The table shipped in `data/lipsync/units.toml`.
pub const BUILTIN_UNITS: &str = include_str!("../../data/lipsync/units.toml");

/// Linear ramp: 0 at `a`, 1 at `b` (a step at `b` when they meet).
fn ramp(t: f64, a: f64, b: f64) -> f64 {
    if t >= b {
        1.0
    } else if t <= a {
        0.0
    } else {
        (t - a) / (b - a)
    }
}

/// 0 before `start - lead`, rising to 1 at `start`, 1 until `end`, 0 again at `end + release`.
fn envelope(t: f64, start: f64, end: f64, lead: f64, release: f64) -> f64 {
    if t <= end {
        ramp(t, start - lead, start)
    } else {
        1.0 - ramp(t, end, end + release)
    }
}

impl Coarticulation {
    /// The shipped parameters and targets.
    pub fn builtin() -> Coarticulation {
        Coarticulation::parse(BUILTIN_UNITS, "data/lipsync/units.toml").expect("the shipped unit table is valid")
    }

    /// Parse a table in the format of `data/lipsync/units.toml`; `file` names it in errors.
    pub fn parse(text: &str, file: &str) -> Result<Coarticulation> {
        #[derive(serde::Deserialize)]
        #[serde(deny_unknown_fields)]
        struct Params {
            attack: f64,
            release: f64,
            anticipate: f64,
            rounded: Vec<String>,
            rounding_units: Vec<String>,
            closure: Vec<String>,
            closure_core: f64,
            closure_zero: Vec<String>,
        }
        #[derive(serde::Deserialize)]
        #[serde(deny_unknown_fields)]
        struct Raw {
            coarticulation: Params,
            visemes: BTreeMap<String, BTreeMap<String, f64>>,
        }
        let raw: Raw =
            toml::from_str(text).map_err(|e| LipsyncError(format!("{file}: {}", e.message().replace('\n', " "))))?;
        let p = raw.coarticulation;
        for (name, v) in [("attack", p.attack), ("release", p.release), ("anticipate", p.anticipate)] {
            if !(v.is_finite() && (0.0..=2.0).contains(&v)) {
                return err(format!("{file}: coarticulation.{name} = {v}: must be 0 to 2 seconds"));
            }
        }
        if !(p.closure_core.is_finite() && p.closure_core > 0.0 && p.closure_core <= 1.0) {
            return err(format!("{file}: coarticulation.closure_core = {}: must be in (0, 1]", p.closure_core));
        }
        let visemes = |what: &str, names: &[String]| -> Result<Vec<Viseme>> {
            names
                .iter()
                .map(|n| {
                    Viseme::parse(n)
                        .ok_or_else(|| LipsyncError(format!("{file}: coarticulation.{what}: '{n}' is not a viseme")))
                })
                .collect()
        };
        let units = |what: &str, names: &[String]| -> Result<Vec<usize>> {
            names
                .iter()
                .map(|n| unit_index(n).ok_or_else(|| LipsyncError(format!("{file}: {what}: '{n}' is not a face unit"))))
                .collect()
        };
        let mut targets = [[0.0f32; UNITS.len()]; 15];
        for v in Viseme::ALL {
            let Some(ws) = raw.visemes.get(v.name()) else {
                return err(format!("{file}: [visemes] has no '{}'", v.name()));
            };
            for (unit, &w) in ws {
                let u = unit_index(unit).ok_or_else(|| {
                    LipsyncError(format!(
                        "{file}: visemes.{}: '{unit}' is not a face unit ({})",
                        v.name(),
                        UNITS.join(", ")
                    ))
                })?;
                if !(w.is_finite() && (0.0..=1.0).contains(&w)) {
                    return err(format!("{file}: visemes.{}.{unit} = {w}: weights are 0 to 1", v.name()));
                }
                targets[v as usize][u] = w as f32;
            }
        }
        if let Some(extra) = raw.visemes.keys().find(|k| Viseme::parse(k).is_none()) {
            return err(format!("{file}: [visemes] '{extra}' is not a viseme"));
        }
        Ok(Coarticulation {
            attack: p.attack,
            release: p.release,
            anticipate: p.anticipate,
            rounded: visemes("rounded", &p.rounded)?,
            rounding_units: units("coarticulation.rounding_units", &p.rounding_units)?,
            closure: visemes("closure", &p.closure)?,
            closure_core: p.closure_core,
            closure_zero: units("coarticulation.closure_zero", &p.closure_zero)?,
            targets,
        })
    }

    /// The closure core of a key: its middle `closure_core` fraction.
    fn core(&self, k: &VisemeKey) -> (f64, f64) {
        let margin = 0.5 * (1.0 - self.closure_core) * (k.end - k.start);
        (k.start + margin, k.end - margin)
    }

    /// Unit weights at time `t` over `keys` (sorted, covering the clip), by the model above.
    pub fn weights_at(&self, keys: &[VisemeKey], t: f64) -> UnitWeights {
        // Only keys whose windows reach t count: from the first that has not finished
        // releasing to the last that has begun its attack or anticipation (keys tile the
        // clip, so their ends ascend). Keeps long lines linear in their length.
        let lead = self.attack.max(self.anticipate);
        let lo = keys.partition_point(|k| k.end + self.release < t);
        let hi = lo + keys[lo..].partition_point(|k| k.start - lead <= t);
        let keys = &keys[lo..hi];
        let mut acc = [0.0f64; UNITS.len()];
        let mut total = 0.0f64;
        for k in keys {
            let a = envelope(t, k.start, k.end, self.attack, self.release);
            if a > 0.0 {
                total += a;
                for (s, &w) in acc.iter_mut().zip(&self.targets[k.viseme as usize]) {
                    *s += a * w as f64;
                }
            }
        }
        if total > 0.0 {
            acc.iter_mut().for_each(|s| *s /= total);
        }
        for k in keys.iter().filter(|k| self.rounded.contains(&k.viseme)) {
            let e = envelope(t, k.start, k.end, self.anticipate.max(self.attack), self.release);
            for &u in &self.rounding_units {
                acc[u] = acc[u].max(e * self.targets[k.viseme as usize][u] as f64);
            }
        }
        for k in keys.iter().filter(|k| self.closure.contains(&k.viseme) && k.start <= t && t <= k.end) {
            let (c0, c1) = self.core(k);
            // A nanosecond of slack: a time written as the core's edge (0.675) and the edge
            // computed (0.70 - 0.025) differ in the last bit.
            let c = if t < c0 - 1e-9 {
                ramp(t, k.start, c0)
            } else if t > c1 + 1e-9 {
                1.0 - ramp(t, c1, k.end)
            } else {
                1.0
            };
            for &u in &self.closure_zero {
                acc[u] *= 1.0 - c;
            }
        }
        acc.map(|s| s.clamp(0.0, 1.0) as f32)
    }

    /// The clip's key times: every frame before `duration`, `duration` itself, and each
    /// closure core's edges; ascending, none closer than a microsecond.
    pub fn key_times(&self, keys: &[VisemeKey], duration: f64, fps: f64) -> Vec<f64> {
        let mut times: Vec<f64> = (0..).map(|k| k as f64 / fps).take_while(|&t| t < duration - 1e-6).collect();
        times.push(duration);
        for k in keys.iter().filter(|k| self.closure.contains(&k.viseme)) {
            let (c0, c1) = self.core(k);
            times.extend([c0, c1].into_iter().filter(|&t| t > 0.0 && t < duration));
        }
        times.sort_by(f64::total_cmp);
        times.dedup_by(|b, a| (*b - *a).abs() < 1e-6);
        times
    }

    /// The clip of `keys`, `duration` seconds long, sampled at `fps`.
    pub fn clip(&self, keys: &[VisemeKey], duration: f64, fps: f64) -> Clip {
        let times = self.key_times(keys, duration, fps);
        let weights = times.iter().map(|&t| self.weights_at(keys, t).to_vec()).collect();
        Clip {
            names: UNITS.iter().map(|s| s.to_string()).collect(),
            times,
            weights,
            duration,
            fps,
            visemes: keys.to_vec(),
            source: String::new(),
        }
    }
}
