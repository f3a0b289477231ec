//! A 1D locomotion blend space: idle (speed 0) <-> walk <-> run, driven by speed.
//!
//! * Weights are piecewise linear in speed between neighbouring reference speeds; at or below
//!   0 only idle, at or above the fastest clip only that clip. Between two gaits (walk and
//!   run) the blend can be narrowed to the middle `gait_blend` of the gap (scene
//!   `clips.gait_blend`): a walk and a gallop blended half and half move no paw with the
//!   ground, so below the band the walk plays faster and above it the run slower.
//! * Locomotion clips (every entry but idle) share one normalised phase per agent, so walk
//!   and run stay foot-synchronised; clip time = ((phase + clip phase offset) mod 1) * duration.
//! * The phase advances at the rate that makes the blended stride cover the ground at the
//!   agent's speed: cycles per second = v / sum(w_i * stride_i), stride_i = speed_i * duration_i
//!   (idle's stride is 0). With weights from [`BlendSpace::weights`] and v between walk and run
//!   this is the weight-blended cycle duration scaled by the playback rate
//!   `v / (blended stride / blended duration)`; below walk speed the walk plays at its own rate.

use super::scene::CrowdDesc;
use crate::anim::{Layer, MAX_LAYERS};
use crate::asset::Model;

/// One clip of the blend space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Entry {
    /// Clip index in the model.
    pub clip: u32,
    /// Seconds per loop.
    pub duration: f32,
    /// Reference speed (m/s, world): at this speed the clip alone does not slide.
    pub speed: f32,
    /// Normalised phase offset of this clip's cycle (0 to 1).
    pub phase: f32,
}

impl Entry {
    /// Metres travelled per cycle at the reference speed.
    pub fn stride(&self) -> f32 {
        self.speed * self.duration
    }
}

/// Entries in increasing speed; entry 0 is idle (speed 0), the others are locomotion cycles.
#[derive(Clone, Debug, PartialEq)]
pub struct BlendSpace {
    pub entries: Vec<Entry>,
    /// The part of each gap between locomotion entries (walk to run), centred, over which
    /// they blend; 1: all of it (scene `clips.gait_blend`).
    pub gait_blend: f32,
}

/// Why a crowd's clips do not fit its model.
#[derive(Debug, thiserror::Error)]
#[error("{model}: {msg}")]
pub struct ClipError {
    /// The model's source (path or builtin name).
    pub model: String,
    pub msg: String,
}

impl BlendSpace {
    /// Entries from (clip, duration, speed, phase) tuples; speeds must increase from 0.
    pub fn new(entries: Vec<Entry>) -> BlendSpace {
        assert!((2..=MAX_LAYERS).contains(&entries.len()));
        assert_eq!(entries[0].speed, 0.0);
        assert!(entries.windows(2).all(|w| w[1].speed > w[0].speed));
        BlendSpace { entries, gait_blend: 1.0 }
    }

    /// The same space with locomotion entries blending over `band` (0 to 1] of each gap.
    pub fn with_gait_blend(mut self, band: f32) -> BlendSpace {
        self.gait_blend = band.clamp(1e-3, 1.0);
        self
    }

    /// Resolve a crowd's clip roles against its model (names or `#N` indices).
    pub fn from_model(model: &Model, desc: &CrowdDesc) -> Result<BlendSpace, ClipError> {
        let mut entries = Vec::new();
        for r in desc.roles() {
            let clip = model.find_clip(&r.name).ok_or_else(|| ClipError {
                model: model.source.clone(),
                msg: format!("no clip '{}' (clips: {})", r.name, clip_names(model)),
            })?;
            let duration = model.clips[clip].duration;
            if duration <= 0.0 {
                return Err(ClipError {
                    model: model.source.clone(),
                    msg: format!("clip '{}' has no duration", r.name),
                });
            }
            if let Some(prev) =
                entries.last().filter(|e: &&Entry| r.speed.partial_cmp(&e.speed) != Some(std::cmp::Ordering::Greater))
            {
                return Err(ClipError {
                    model: model.source.clone(),
                    msg: format!(
                        "clip '{}' has speed {} m/s, not above the previous role's {} m/s (speeds must increase: idle 0, walk, run)",
                        r.name, r.speed, prev.speed
                    ),
                });
            }
            entries.push(Entry { clip: clip as u32, duration, speed: r.speed, phase: r.phase });
        }
        Ok(BlendSpace::new(entries).with_gait_blend(desc.clips.gait_blend))
    }

    /// Why the gait band is too narrow, if it is: outside it one gait plays alone, at most
    /// twice or half its own rate ([`BlendSpace::cycle_rate`]), so the band must reach within
    /// that of both gaits.
    pub fn gait_band_error(&self) -> Option<String> {
        let g = self.gait_blend;
        for w in self.entries.windows(2).skip(1) {
            let (a, b) = (w[0].speed, w[1].speed);
            let side = 0.5 * (1.0 - g) * (b - a);
            if side > a || side > 0.5 * b {
                let need = (1.0 - 2.0 * a / (b - a)).max(1.0 - b / (b - a));
                return Some(format!(
                    "{g}: the {a:.2} and {b:.2} m/s gaits would each play alone beyond twice or half their rate; use at least {need:.2}"
                ));
            }
        }
        None
    }

    pub fn len(&self) -> usize {
        self.entries.len()
    }

    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// Target weights at `speed` (m/s), one per entry, zero-padded to [`MAX_LAYERS`]; sum 1.
    pub fn weights(&self, speed: f32) -> [f32; MAX_LAYERS] {
        let e = &self.entries;
        let mut w = [0.0; MAX_LAYERS];
        let last = e.len() - 1;
        if speed >= e[last].speed {
            w[last] = 1.0;
            return w;
        }
        let k = e.iter().rposition(|x| x.speed <= speed).unwrap_or(0);
        let mut t = ((speed - e[k].speed) / (e[k + 1].speed - e[k].speed)).clamp(0.0, 1.0);
        if k >= 1 {
            // Between two gaits: the blend happens over the middle `gait_blend` of the gap.
            t = ((t - 0.5) / self.gait_blend + 0.5).clamp(0.0, 1.0);
        }
        w[k] = 1.0 - t;
        w[k + 1] = t;
        w
    }

    /// Locomotion cycles per second for speed `v` (m/s) under weights `w`: v / blended stride,
    /// kept within half and twice the blended nominal rate (when weights lag the speed during a
    /// crossfade). 0 when no locomotion clip has weight.
    pub fn cycle_rate(&self, v: f32, w: &[f32; MAX_LAYERS]) -> f32 {
        let (mut wsum, mut stride, mut dur) = (0.0, 0.0, 0.0);
        for (e, &wi) in self.entries.iter().zip(w).skip(1) {
            wsum += wi;
            stride += wi * e.stride();
            dur += wi * e.duration;
        }
        if wsum <= 1e-6 {
            return 0.0;
        }
        let nominal = wsum / dur;
        if stride <= 1e-9 {
            return nominal;
        }
        (v / stride).clamp(0.5 * nominal, 2.0 * nominal)
    }

    /// Layers for weights `w`, locomotion phase `phase` (0..1) and idle clock `idle_t` (s).
    /// Slot i holds entry i (stable slots); unused slots have weight 0.
    pub fn layers(&self, w: &[f32; MAX_LAYERS], phase: f32, idle_t: f32) -> [Layer; MAX_LAYERS] {
        let mut out = [Layer::default(); MAX_LAYERS];
        for (i, e) in self.entries.iter().enumerate() {
            let time =
                if i == 0 { idle_t.rem_euclid(e.duration) } else { (phase + e.phase).rem_euclid(1.0) * e.duration };
            out[i] = Layer::new(e.clip, time.min(e.duration), w[i]);
        }
        out
    }
}

fn clip_names(model: &Model) -> String {
    let names: Vec<String> = model.clips.iter().enumerate().map(|(i, c)| c.label(i)).collect();
    names.join(", ")
}

/// Move weights `w` towards `target` along the straight line between them by at most
/// `max_step` in any component (both sum to 1, so the result does too).
pub fn crossfade(w: &mut [f32; MAX_LAYERS], target: &[f32; MAX_LAYERS], max_step: f32) {
    let d = w.iter().zip(target).map(|(a, b)| (b - a).abs()).fold(0.0, f32::max);
    if d <= max_step || d == 0.0 {
        *w = *target;
        return;
    }
    let k = max_step / d;
    for (a, b) in w.iter_mut().zip(target) {
        *a += (b - *a) * k;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::asset::builtin::{IDLE_CYCLE_S, RUN_CYCLE_S, RUN_SPEED_MPS, WALK_CYCLE_S, WALK_SPEED_MPS};

    pub(crate) fn builtin_space() -> BlendSpace {
        BlendSpace::new(vec![
            Entry { clip: 0, duration: IDLE_CYCLE_S, speed: 0.0, phase: 0.0 },
            Entry { clip: 1, duration: WALK_CYCLE_S, speed: WALK_SPEED_MPS, phase: 0.0 },
            Entry { clip: 2, duration: RUN_CYCLE_S, speed: RUN_SPEED_MPS, phase: 0.0 },
        ])
    }

    #[test]
    fn a_narrow_gait_blend_plays_one_gait_outside_its_band_and_keeps_the_stride() {
        let bs = builtin_space().with_gait_blend(0.5);
        let (vw, vr) = (WALK_SPEED_MPS, RUN_SPEED_MPS);
        let at = |f: f32| bs.weights(vw + f * (vr - vw));
        // The first and last quarters of the gap play one gait; the middle blends linearly.
        assert_eq!(&at(0.2)[..3], &[0.0, 1.0, 0.0]);
        assert_eq!(&at(0.8)[..3], &[0.0, 0.0, 1.0]);
        let mid = at(0.5);
        assert!((mid[1] - 0.5).abs() < 1e-6 && (mid[2] - 0.5).abs() < 1e-6, "{mid:?}");
        let q = at(0.375);
        assert!((q[1] - 0.75).abs() < 1e-5, "{q:?}");
        // Idle to walk is not a gait change: still linear.
        assert_eq!(bs.weights(0.5 * vw), builtin_space().weights(0.5 * vw));
        // Whatever the weights, the cycle rate covers the ground: rate * blended stride = v.
        for f in [0.1f32, 0.3, 0.5, 0.7, 0.9] {
            let v = vw + f * (vr - vw);
            let w = bs.weights(v);
            let stride: f32 = bs.entries.iter().zip(&w).map(|(e, &wi)| wi * e.stride()).sum();
            assert!((bs.cycle_rate(v, &w) * stride - v).abs() < 1e-4, "at {v} m/s");
        }
    }

    #[test]
    fn speeds_that_do_not_increase_are_an_error_not_a_panic() {
        let model = crate::asset::builtin::build_humanoid();
        let mut desc = crate::crowd::scene::default_scene().crowds[0].clone();
        desc.clips.walk.speed = Some(3.0);
        desc.clips.run.speed = Some(2.0);
        let e = BlendSpace::from_model(&model, &desc).err().expect("run slower than walk");
        assert!(e.to_string().contains("speeds must increase"), "{e}");
        desc.clips.run.speed = Some(f32::NAN);
        assert!(BlendSpace::from_model(&model, &desc).is_err());
        desc.clips.run.speed = Some(4.0);
        assert!(BlendSpace::from_model(&model, &desc).is_ok());
        // A band so narrow that the walk would play alone at more than twice its rate.
        desc.clips.walk.speed = Some(1.0);
        desc.clips.run.speed = Some(5.0);
        desc.clips.gait_blend = 0.3;
        let e = BlendSpace::from_model(&model, &desc).unwrap().gait_band_error().expect("band too narrow");
        assert!(e.contains("use at least 0.50"), "{e}");
        desc.clips.gait_blend = 0.5;
        assert_eq!(BlendSpace::from_model(&model, &desc).unwrap().gait_band_error(), None);
    }

    #[test]
    fn blend_weights_at_and_between_reference_speeds() {
        let bs = builtin_space();
        let (vw, vr) = (WALK_SPEED_MPS, RUN_SPEED_MPS);
        assert_eq!(bs.weights(-1.0)[..4], [1.0, 0.0, 0.0, 0.0]);
        assert_eq!(bs.weights(0.0)[..4], [1.0, 0.0, 0.0, 0.0]);
        assert_eq!(bs.weights(vw)[..4], [0.0, 1.0, 0.0, 0.0]);
        assert_eq!(bs.weights(vr)[..4], [0.0, 0.0, 1.0, 0.0]);
        assert_eq!(bs.weights(vr + 5.0)[..4], [0.0, 0.0, 1.0, 0.0]);
        let w = bs.weights(0.25 * vw);
        assert!((w[0] - 0.75).abs() < 1e-6 && (w[1] - 0.25).abs() < 1e-6);
        let w = bs.weights(0.5 * (vw + vr));
        assert!((w[1] - 0.5).abs() < 1e-6 && (w[2] - 0.5).abs() < 1e-6);
        for k in 0..=100 {
            let v = k as f32 * 0.04;
            let w = bs.weights(v);
            assert!((w.iter().sum::<f32>() - 1.0).abs() < 1e-6, "sum at {v}");
            assert!(w.iter().all(|&x| (0.0..=1.0).contains(&x)));
            // Linear: the weight-averaged reference speed is the speed itself (in range).
            let s: f32 = bs.entries.iter().zip(&w).map(|(e, wi)| e.speed * wi).sum();
            assert!((s - v.min(vr)).abs() < 1e-5, "at {v}: {s}");
        }
    }

    #[test]
    fn blend_cycle_rate_matches_stride_to_speed() {
        let bs = builtin_space();
        for k in 1..=30 {
            let v = k as f32 * 0.1;
            let w = bs.weights(v);
            let c = bs.cycle_rate(v, &w);
            let stride: f32 = bs.entries.iter().zip(&w).map(|(e, wi)| e.stride() * wi).sum();
            assert!((stride * c - v).abs() < 1e-4, "at {v}: {stride} m x {c} /s");
        }
        let w = bs.weights(WALK_SPEED_MPS);
        assert!((bs.cycle_rate(WALK_SPEED_MPS, &w) - 1.0 / WALK_CYCLE_S).abs() < 1e-5);
        assert_eq!(bs.cycle_rate(0.0, &bs.weights(0.0)), 0.0);
    }

    #[test]
    fn blend_layers_share_phase() {
        let bs = builtin_space();
        let w = bs.weights(2.2);
        for k in 0..50 {
            let ph = k as f32 / 50.0;
            let l = bs.layers(&w, ph, 7.3);
            assert!((l[1].time / WALK_CYCLE_S - ph).abs() < 1e-5);
            assert!((l[2].time / RUN_CYCLE_S - ph).abs() < 1e-5);
            assert!((l[0].time - 7.3 % IDLE_CYCLE_S).abs() < 1e-4);
            assert_eq!(l[3].weight, 0.0);
        }
    }

    #[test]
    fn crossfade_is_rate_limited_and_sums_to_one() {
        let mut w = [0.0; MAX_LAYERS];
        w[0] = 1.0;
        let mut target = [0.0; MAX_LAYERS];
        target[1] = 1.0;
        for step in 1..=4 {
            crossfade(&mut w, &target, 0.25);
            assert!((w[1] - 0.25 * step as f32).abs() < 1e-6);
            assert!((w.iter().sum::<f32>() - 1.0).abs() < 1e-6);
        }
        assert_eq!(w, target);
    }
}
