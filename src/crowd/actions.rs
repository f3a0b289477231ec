//! Upper-body (or any masked) actions in a crowd: an agent walking, running or standing
//! starts an action at random (`probability` per second), plays its clip on the action's
//! mask for a drawn duration with an eased blend in and out, while the blend space keeps
//! driving the other nodes, phase and all.
//!
//! The action is one more layer on top of the locomotion layers. The sample pass normalises
//! weights per node, so for the action to take a share `e` (its envelope, 0 to 1) of the
//! nodes its mask covers, its weight is `e / (1 - e)` times the locomotion weights' sum
//! (which the blend space keeps at 1), with `e` capped at [`MAX_SHARE`]: at full strength the
//! locomotion keeps 0.1 % of those nodes, which no one can see. Nodes outside the mask keep
//! the locomotion exactly.

use super::rng::Rng;
use crate::anim::Layer;

/// The largest share of its mask's nodes an action takes.
pub const MAX_SHARE: f32 = 0.999;

/// One action a crowd's agents can play, resolved against the character.
#[derive(Clone, Debug, PartialEq)]
pub struct Action {
    pub clip: u32,
    /// Seconds; the clip loops for as long as the action lasts.
    pub clip_duration: f32,
    /// Mask index in the character's masks (None: every node).
    pub mask: Option<u16>,
    /// Chance per second that an agent with no action starts this one.
    pub probability: f32,
    /// Seconds an action lasts, `[min, max]` (each start draws its own).
    pub duration: [f32; 2],
    pub blend_in: f32,
    pub blend_out: f32,
    /// Props mask: when not 0, only agents carrying one of these props play it.
    pub props: u32,
}

/// An agent's running action.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Running {
    /// Index into the crowd's actions.
    pub action: usize,
    /// Seconds since it started.
    pub t: f32,
    /// Seconds it lasts.
    pub length: f32,
}

fn smooth(x: f32) -> f32 {
    let x = x.clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

impl Running {
    /// The action's strength now: eased in over `blend_in`, out over `blend_out` (both
    /// shortened to fit an action shorter than their sum).
    pub fn envelope(&self, a: &Action) -> f32 {
        let scale = (self.length / (a.blend_in + a.blend_out).max(1e-6)).min(1.0);
        let (bi, bo) = (a.blend_in * scale, a.blend_out * scale);
        let rise = if bi > 0.0 { smooth(self.t / bi) } else { 1.0 };
        let fall = if bo > 0.0 { smooth((self.length - self.t) / bo) } else { 1.0 };
        rise.min(fall)
    }

    /// The layer it adds, given the sum of the locomotion layers' weights.
    pub fn layer(&self, a: &Action, locomotion_weight: f32) -> Layer {
        let e = self.envelope(a).min(MAX_SHARE);
        let time = if a.clip_duration > 0.0 { self.t.rem_euclid(a.clip_duration) } else { 0.0 };
        Layer { mask: a.mask, ..Layer::new(a.clip, time, locomotion_weight * e / (1.0 - e)) }
    }
}

/// Advance an agent's action by `dt`: end it when its time is up, or maybe start one (each
/// action in turn gets its chance, `1 - (1 - p)^dt`).
pub fn step(running: &mut Option<Running>, actions: &[Action], carried: u32, rng: &mut Rng, dt: f32) {
    if let Some(r) = running {
        r.t += dt;
        if r.t >= r.length {
            *running = None;
        }
        return;
    }
    for (k, a) in actions.iter().enumerate() {
        if a.props != 0 && a.props & carried == 0 {
            continue;
        }
        let chance = 1.0 - (1.0 - a.probability).powf(dt);
        if rng.unit() < chance {
            *running = Some(Running { action: k, t: 0.0, length: rng.range(a.duration[0], a.duration[1]) });
            return;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wave() -> Action {
        Action {
            clip: 3,
            clip_duration: 1.0,
            mask: Some(1),
            probability: 0.5,
            duration: [2.0, 2.0],
            blend_in: 0.4,
            blend_out: 0.4,
            props: 0,
        }
    }

    #[test]
    fn envelope_eases_in_holds_and_out() {
        let a = wave();
        let r = |t: f32| Running { action: 0, t, length: 2.0 }.envelope(&a);
        assert_eq!(r(0.0), 0.0);
        assert!((r(0.2) - 0.5).abs() < 1e-6);
        assert_eq!((r(0.4), r(1.0), r(1.6)), (1.0, 1.0, 1.0));
        assert!((r(1.8) - 0.5).abs() < 1e-6);
        assert_eq!(r(2.0), 0.0);
        // A short action scales both ramps to fit.
        let short = Running { action: 0, t: 0.2, length: 0.4 }.envelope(&a);
        assert!((short - 1.0).abs() < 1e-6);
    }

    #[test]
    fn full_strength_takes_the_masked_nodes() {
        let a = wave();
        let l = Running { action: 0, t: 1.0, length: 2.0 }.layer(&a, 1.0);
        let share = l.weight / (l.weight + 1.0);
        assert!((share - MAX_SHARE).abs() < 1e-4 && l.mask == Some(1) && l.clip == 3);
        assert_eq!(Running { action: 0, t: 0.0, length: 2.0 }.layer(&a, 1.0).weight, 0.0);
    }

    #[test]
    fn starts_at_the_stated_rate() {
        let a = Action { probability: 0.2, duration: [0.0, 0.0], ..wave() };
        let mut rng = Rng::new(7, 1);
        let (dt, mut starts, mut run) = (1.0 / 60.0, 0, None);
        for _ in 0..60 * 2000 {
            step(&mut run, std::slice::from_ref(&a), 0, &mut rng, dt);
            if run.is_some() {
                starts += 1;
            }
        }
        // Zero-length actions end on the next step; about 0.2 starts per second of waiting.
        let rate = starts as f32 / 2000.0;
        assert!((rate - 0.2).abs() < 0.03, "{rate} starts per second");
        // An action that needs a prop starts only for agents carrying it.
        let rifle = Action { props: 0b10, ..a };
        let mut run = None;
        for _ in 0..600 {
            step(&mut run, std::slice::from_ref(&rifle), 0b01, &mut rng, dt);
            assert!(run.is_none());
        }
    }
}
