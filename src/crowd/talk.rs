//! Talking agents (`[[crowd.talk]]`, issue 12 section 3): the agents of a crowd within a
//! distance of the camera speak lines one after another, with a pause between, and blink;
//! each frame they get morph weights for their character's targets, which the skin pass's
//! morph stage applies on the GPU (only near agents have any: the rest cost nothing).
//!
//! The lines are lip-sync clips ([`crate::lipsync::Clip`]) made when the scene loads: from
//! text through espeak-ng, from phoneme files, or read from prepared JSON. Each agent has its
//! own schedule, from a hash of its index: which line it starts with, where in its
//! speak-pause cycle it is, its pause length and blink rhythm. So a group does not talk or
//! blink in unison, and the result is deterministic. Blinks are layered over the line: the
//! blink units take the larger of the clip's value and the blink's.

use super::scene::TalkDesc;
use crate::asset::Model;
use crate::lipsync::{self, Clip};
use glam::Vec3;

/// One line an agent can speak.
#[derive(Clone, Debug)]
struct Line {
    clip: Clip,
}

/// One `[[crowd.talk]]` entry, ready to play.
#[derive(Clone, Debug)]
pub struct TalkGroup {
    pub within: f32,
    pub look_at: bool,
    lines: Vec<Line>,
    /// Per line, per channel: the (primitive, target)s it drives (empty: none of the
    /// character's targets has its name).
    targets: Vec<Vec<Vec<(usize, usize)>>>,
    pause: [f32; 2],
    blink_every: f32,
    /// The character's blink targets, (primitive, target).
    blinks: Vec<(usize, usize)>,
}

/// The talking of one crowd: its groups, and which group each agent belongs to.
#[derive(Clone, Debug)]
pub struct Talk {
    pub groups: Vec<TalkGroup>,
    /// Morph targets per primitive of the character (the weights' shape).
    shape: Vec<usize>,
    /// Scratch: one line's sampled channels.
    scratch: Vec<f32>,
}

/// What went wrong making a crowd's lines, in one line naming what.
pub type Result<T> = std::result::Result<T, String>;

fn hash(i: u32, salt: u32) -> f32 {
    let h = (i ^ salt.wrapping_mul(0x27d4_eb2d)).wrapping_mul(0x9E37_79B9).rotate_left(15).wrapping_mul(0x85EB_CA6B);
    (h >> 8) as f32 / (1u32 << 24) as f32
}

/// Where each of `names` goes in `model` (every primitive with a target of that name).
fn map_names(model: &Model, names: &[String]) -> Vec<Vec<(usize, usize)>> {
    names
        .iter()
        .map(|n| {
            model.primitives.iter().enumerate().filter_map(|(p, prim)| prim.morph_index(n).map(|k| (p, k))).collect()
        })
        .collect()
}

impl Talk {
    /// The lines of `descs` for `model` (`what` names the crowd in errors). Texts go through
    /// espeak-ng now; a character without morph targets, or whose targets match none of a
    /// line's channels, is an error; channels it lacks are reported once on stderr.
    pub fn new(model: &Model, descs: &[TalkDesc], what: &str) -> Result<Talk> {
        let shape: Vec<usize> = model.primitives.iter().map(|p| p.morphs.len()).collect();
        if shape.iter().all(|&n| n == 0) {
            return Err(format!("{what}: [[crowd.talk]] needs morph targets, and {} has none", model.source));
        }
        let table = lipsync::VisemeTable::builtin();
        let coart = lipsync::Coarticulation::builtin();
        let fps = 30.0;
        let mut groups = Vec::new();
        for (k, d) in descs.iter().enumerate() {
            let at = format!("{what}: talk[{k}]");
            let mut lines = Vec::new();
            for text in &d.lines {
                let s = lipsync::espeak::synthesize(text, &d.voice, None).map_err(|e| format!("{at}.lines: {e}"))?;
                let shown = format!("espeak-ng (text {text:?})");
                let clip = lipsync::clip_from_phonemes(
                    &s.phonemes,
                    lipsync::Alphabet::Espeak,
                    s.duration(),
                    fps,
                    &table,
                    &coart,
                    &shown,
                )
                .map_err(|e| format!("{at}.lines: {e}"))?;
                lines.push(Line { clip });
            }
            for f in &d.phonemes {
                let file = lipsync::phonemes::load(std::path::Path::new(f), 24.0)
                    .map_err(|e| format!("{at}.phonemes: {e}"))?;
                let clip =
                    lipsync::clip_from_phonemes(&file.phonemes, file.alphabet, file.duration, fps, &table, &coart, f)
                        .map_err(|e| format!("{at}.phonemes: {e}"))?;
                lines.push(Line { clip });
            }
            for f in &d.clips {
                let clip = Clip::load(std::path::Path::new(f)).map_err(|e| format!("{at}.clips: {e}"))?;
                lines.push(Line { clip });
            }
            let mut targets = Vec::new();
            for l in &lines {
                let t = map_names(model, &l.clip.names);
                if t.iter().all(|x| x.is_empty()) {
                    return Err(format!(
                        "{at}: {} has no morph target named like any channel of {} ({})",
                        model.source,
                        l.clip.source,
                        l.clip.names.join(", ")
                    ));
                }
                let missing: Vec<&str> =
                    l.clip.names.iter().zip(&t).filter(|(_, x)| x.is_empty()).map(|(n, _)| n.as_str()).collect();
                if !missing.is_empty() {
                    eprintln!(
                        "warning: {at}: {} has no morph target {} (those channels do nothing)",
                        model.source,
                        missing.join(", ")
                    );
                }
                targets.push(t);
            }
            let blinks = map_names(model, &["blink_left".into(), "blink_right".into()]).concat();
            groups.push(TalkGroup {
                within: d.within,
                look_at: d.look_at,
                lines,
                targets,
                pause: d.pause,
                blink_every: d.blink_every,
                blinks,
            });
        }
        Ok(Talk { groups, shape, scratch: Vec::new() })
    }

    /// The group agent `i` belongs to (by its index, so each group gets its share).
    pub fn group_of(&self, i: u32) -> usize {
        (hash(i, 7) * self.groups.len() as f32) as usize % self.groups.len().max(1)
    }

    /// The largest `within` of the groups.
    pub fn reach(&self) -> f32 {
        self.groups.iter().map(|g| g.within).fold(0.0, f32::max)
    }

    /// Agent `i`'s morph weights at scene time `t` (seconds) at `pos`, the camera at `eye`:
    /// one list per primitive into `out`; false (and `out` untouched) when it does not talk
    /// now (out of range).
    pub fn weights(&mut self, i: u32, pos: Vec3, eye: Vec3, t: f64, out: &mut Vec<Vec<f32>>) -> bool {
        let g = &self.groups[self.group_of(i)];
        if pos.distance(eye) > g.within || g.lines.is_empty() {
            return false;
        }
        out.resize(self.shape.len(), Vec::new());
        for (o, &n) in out.iter_mut().zip(&self.shape) {
            o.clear();
            o.resize(n, 0.0);
        }
        // The speak-pause cycle: every line once in the agent's order, each followed by its
        // pause, the whole cycle repeating; the agent starts somewhere in it.
        let pause = g.pause[0] + hash(i, 11) * (g.pause[1] - g.pause[0]);
        let cycle: f64 = g.lines.iter().map(|l| l.clip.duration + pause as f64).sum();
        if cycle > 0.0 {
            let first = (hash(i, 13) * g.lines.len() as f32) as usize;
            let mut local = (t + hash(i, 17) as f64 * cycle).rem_euclid(cycle);
            for k in 0..g.lines.len() {
                let li = (first + k) % g.lines.len();
                let d = g.lines[li].clip.duration;
                if local < d {
                    self.scratch = g.lines[li].clip.sample(local);
                    for (w, to) in self.scratch.iter().zip(&g.targets[li]) {
                        for &(p, tk) in to {
                            out[p][tk] += w;
                        }
                    }
                    break;
                }
                local -= d + pause as f64;
                if local < 0.0 {
                    break; // in the pause after this line
                }
            }
        }
        // Blinks: every blink_every (0.7 to 1.3 of it per agent), 0.08 s closing, 0.04 s
        // closed, 0.12 s opening.
        if g.blink_every > 0.0 {
            let period = (g.blink_every * (0.7 + 0.6 * hash(i, 19))) as f64;
            let b = (t + hash(i, 23) as f64 * period).rem_euclid(period);
            let w = if b < 0.08 {
                b / 0.08
            } else if b < 0.12 {
                1.0
            } else if b < 0.24 {
                1.0 - (b - 0.12) / 0.12
            } else {
                0.0
            } as f32;
            for &(p, k) in &g.blinks {
                out[p][k] = out[p][k].max(w);
            }
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn talk(model: &Model) -> Talk {
        let dir = env!("CARGO_MANIFEST_DIR");
        let d = TalkDesc {
            phonemes: vec![format!("{dir}/tests/data/lipsync/moon_pie.txt")],
            within: 10.0,
            pause: [0.5, 0.5],
            ..Default::default()
        };
        Talk::new(model, &[d], "crowd[0]").unwrap()
    }

    #[test]
    fn agents_in_range_speak_the_line_and_blink_the_rest_do_not() {
        let model = crate::asset::builtin::build_humanoid();
        let mut t = talk(&model);
        let mut w = Vec::new();
        assert!(!t.weights(3, Vec3::new(0.0, 0.0, 20.0), Vec3::ZERO, 1.0, &mut w), "20 m away: silent");
        // Over 10 s an agent in range moves its jaw at some frames, rests in its pauses, and
        // blinks fully at least once.
        let jaw = model.primitives[0].morph_index("jaw_drop").unwrap();
        let blink = model.primitives[0].morph_index("blink_left").unwrap();
        let (mut jaw_max, mut blink_max, mut silent) = (0f32, 0f32, 0);
        for f in 0..300 {
            assert!(t.weights(3, Vec3::new(1.0, 0.0, 2.0), Vec3::ZERO, f as f64 / 30.0, &mut w));
            jaw_max = jaw_max.max(w[0][jaw]);
            blink_max = blink_max.max(w[0][blink]);
            silent += w[0].iter().all(|&x| x == 0.0) as usize;
        }
        assert!(
            jaw_max > 0.3 && blink_max > 0.99 && silent > 10,
            "jaw {jaw_max}, blink {blink_max}, {silent} silent frames"
        );
        // Agents are not in unison.
        let mut a = Vec::new();
        t.weights(4, Vec3::ZERO, Vec3::ZERO, 0.9, &mut a);
        t.weights(5, Vec3::ZERO, Vec3::ZERO, 0.9, &mut w);
        assert_ne!(a, w);
    }

    #[test]
    fn a_character_without_targets_is_an_error() {
        let mut model = crate::asset::builtin::build_humanoid();
        for p in &mut model.primitives {
            p.morphs.clear();
        }
        let d = TalkDesc { lines: vec!["hi".into()], ..Default::default() };
        let e = Talk::new(&model, &[d], "crowd[0]").unwrap_err();
        assert!(e.contains("needs morph targets"), "{e}");
    }
}
