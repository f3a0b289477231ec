//! A crowd that is not a crowd of clones: per agent, a colour for each of the character's
//! texture regions (skin, shirt, trousers, hair) drawn from the scene's palettes, and a
//! height scale.
//!
//! The built-in's base texture carries a region code in its alpha (asset::builtin); the draw
//! pass reads it at the nearest texel (unfiltered, so no seam between two regions ever shows
//! a third) and multiplies the texel by the agent's ratio for that region: the palette colour
//! over the region's own reference colour, per channel in linear light. A texel's shading
//! detail (stripes, grain) is kept; its hue becomes the palette's. Regions are packed per
//! instance as half floats (`InstanceGpu::regions`).

use super::rng::Rng;
use glam::Vec3;

/// Region codes in the base texture's alpha: 0 none (shoes, belt, eyes), then these.
pub const REGIONS: [&str; 4] = ["skin", "shirt", "trousers", "hair"];

/// Palettes per region (linear RGB; empty: the region keeps its colour) and a height range.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Variety {
    pub palettes: [Vec<Vec3>; 4],
    /// Uniform scale range per agent, `[min, max]`; `[1, 1]`: all the same.
    pub height: [f32; 2],
}

/// What one agent got.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Look {
    /// Per region: the ratio the draw pass multiplies the texel by (1 = unchanged).
    pub ratios: [Vec3; 4],
    pub height: f32,
}

impl Default for Look {
    fn default() -> Self {
        Look { ratios: [Vec3::ONE; 4], height: 1.0 }
    }
}

pub use crate::asset::srgb_to_linear;

/// `#rrggbb` to linear RGB.
pub fn parse_hex(s: &str) -> Option<Vec3> {
    let h = s.strip_prefix('#')?;
    if h.len() != 6 || !h.is_ascii() {
        return None;
    }
    let b = |i: usize| u8::from_str_radix(&h[i..i + 2], 16).ok().map(|v| v as f32 / 255.0);
    Some(srgb_to_linear(Vec3::new(b(0)?, b(2)?, b(4)?)))
}

impl Variety {
    /// Agent `agent`'s look for a character whose regions have the linear reference colours
    /// `reference` (None: no region codes, so only the height varies).
    pub fn choose(&self, reference: Option<&[Vec3; 4]>, seed: u64, agent: u64) -> Look {
        let mut rng = Rng::new(seed ^ 0x5641_5249_4554, agent);
        let mut look = Look::default();
        for (k, pal) in self.palettes.iter().enumerate() {
            // One draw per region whatever the palette, so adding a palette keeps the others.
            let pick = rng.below(pal.len().max(1));
            if let (Some(r), Some(c)) = (reference, pal.get(pick)) {
                let refc = r[k].max(Vec3::splat(1e-3));
                look.ratios[k] = (*c / refc).clamp(Vec3::splat(0.0), Vec3::splat(60000.0));
            }
        }
        let [lo, hi] = self.height;
        look.height = if hi > lo { rng.range(lo, hi) } else { lo.max(1e-3) };
        look
    }
}

pub use crate::passes::types::{f16_bits, pack_ratios, NEUTRAL_REGIONS};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn half_floats_and_packing() {
        assert_eq!(f16_bits(1.0), 0x3c00);
        assert_eq!(f16_bits(0.5), 0x3800);
        assert_eq!(f16_bits(2.0), 0x4000);
        assert_eq!(f16_bits(65504.0), 0x7bff);
        assert_eq!(f16_bits(1e9), 0x7bff);
        assert_eq!(f16_bits(0.0), 0);
        assert_eq!(pack_ratios(&[Vec3::ONE; 4]), NEUTRAL_REGIONS);
        // 0.1 rounds to the nearest half: 0x2e66 (0.099975...).
        assert_eq!(f16_bits(0.1), 0x2e66);
    }

    #[test]
    fn choose_draws_from_palettes_and_heights() {
        let blue = parse_hex("#2040c0").unwrap();
        let v = Variety { palettes: [vec![], vec![blue], vec![], vec![]], height: [0.9, 1.1] };
        let reference = [Vec3::splat(0.5), Vec3::new(0.6, 0.05, 0.05), Vec3::splat(0.1), Vec3::splat(0.05)];
        let look = v.choose(Some(&reference), 3, 7);
        assert_eq!(look.ratios[0], Vec3::ONE, "no palette: unchanged");
        assert!((look.ratios[1] * reference[1] - blue).length() < 1e-5, "shirt becomes blue");
        assert!((0.9..=1.1).contains(&look.height));
        assert_eq!(look, v.choose(Some(&reference), 3, 7), "deterministic");
        assert_eq!(v.choose(None, 3, 7).ratios, [Vec3::ONE; 4], "no regions: colours unchanged");
        assert!(parse_hex("#12345").is_none() && parse_hex("123456").is_none() && parse_hex("#gg0000").is_none());
    }
}
