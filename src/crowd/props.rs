//! Which props each agent of a crowd carries: drawn once per agent from the crowd's seed, at
//! most one prop per joint (props whose sockets hang on one joint are alternatives, taken
//! with their probabilities, the rest of the time none). The props themselves are attached
//! to the character (asset::props); an agent's choice is the bit mask its instance carries.

use super::rng::Rng;

/// One prop a crowd's agents may carry.
#[derive(Clone, Debug, PartialEq)]
pub struct PropChoice {
    /// Its bit in the instance's `props` mask.
    pub bit: u32,
    /// The joint its socket hangs on (alternatives share one).
    pub joint: u32,
    pub probability: f32,
}

/// The props mask of agent `agent` of a crowd seeded `seed`.
pub fn choose(choices: &[PropChoice], seed: u64, agent: u64) -> u32 {
    let mut rng = Rng::new(seed ^ 0x5052_4f50_5321, agent);
    let mut joints: Vec<u32> = choices.iter().map(|c| c.joint).collect();
    joints.sort_unstable();
    joints.dedup();
    let mut mask = 0;
    for j in joints {
        let u = rng.unit();
        let mut acc = 0.0;
        for c in choices.iter().filter(|c| c.joint == j) {
            acc += c.probability;
            if u < acc {
                mask |= 1 << c.bit;
                break;
            }
        }
    }
    mask
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn probabilities_and_one_prop_per_joint() {
        let c = [
            PropChoice { bit: 0, joint: 9, probability: 0.3 },
            PropChoice { bit: 1, joint: 9, probability: 0.2 },
            PropChoice { bit: 2, joint: 5, probability: 0.5 },
        ];
        let n = 20_000;
        let masks: Vec<u32> = (0..n).map(|i| choose(&c, 7, i)).collect();
        let share = |b: u32| masks.iter().filter(|m| *m & (1 << b) != 0).count() as f32 / n as f32;
        assert!((share(0) - 0.3).abs() < 0.02 && (share(1) - 0.2).abs() < 0.02 && (share(2) - 0.5).abs() < 0.02);
        assert!(masks.iter().all(|m| m & 3 != 3), "two props on one joint");
        assert_eq!(masks, (0..n).map(|i| choose(&c, 7, i)).collect::<Vec<_>>(), "deterministic");
    }
}
