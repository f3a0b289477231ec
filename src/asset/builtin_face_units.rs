//! The face's muscle units (in the spirit of FACS action units): each is an offset field over
//! the mask's grid points (see `builtin_face`'s module comment). Names are a contract with
//! the lip-sync work: one morph target per unit, named exactly as [`UNITS`]. A child of
//! `asset::builtin::face`.
//!
//! Every field has compact support (bumps that reach exactly 0), so each target moves only
//! the vertices in its region, and all are multiplied by the mask's border fade. "Left" is
//! the character's left, +X.

use super::{ell, ss, FaceVertex, Layout, Offset, EYE_X, EYE_Y, MOUTH_Y};
use glam::Vec2;

/// The muscle units, in morph-target order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Unit {
    BrowInnerRaiser,
    BrowOuterRaiser,
    BrowLowerer,
    UpperLidRaiser,
    CheekRaiser,
    NoseWrinkler,
    UpperLipRaiser,
    LipCornerPullerLeft,
    LipCornerPullerRight,
    LipCornerDepressor,
    LipPucker,
    LipStretcher,
    LipFunneler,
    LipsPart,
    JawDrop,
    BlinkLeft,
    BlinkRight,
}

/// Unit names, the built-in's morph target names, in order (FACS: AU1, AU2, AU4, AU5, AU6,
/// AU9, AU10, AU12 left and right, AU15, AU18, AU20, AU22, AU25, AU26, AU45 left and right).
pub const UNITS: &[&str] = &[
    "brow_inner_raiser",
    "brow_outer_raiser",
    "brow_lowerer",
    "upper_lid_raiser",
    "cheek_raiser",
    "nose_wrinkler",
    "upper_lip_raiser",
    "lip_corner_puller_left",
    "lip_corner_puller_right",
    "lip_corner_depressor",
    "lip_pucker",
    "lip_stretcher",
    "lip_funneler",
    "lips_part",
    "jaw_drop",
    "blink_left",
    "blink_right",
];

impl Unit {
    pub const ALL: [Unit; 17] = [
        Unit::BrowInnerRaiser,
        Unit::BrowOuterRaiser,
        Unit::BrowLowerer,
        Unit::UpperLidRaiser,
        Unit::CheekRaiser,
        Unit::NoseWrinkler,
        Unit::UpperLipRaiser,
        Unit::LipCornerPullerLeft,
        Unit::LipCornerPullerRight,
        Unit::LipCornerDepressor,
        Unit::LipPucker,
        Unit::LipStretcher,
        Unit::LipFunneler,
        Unit::LipsPart,
        Unit::JawDrop,
        Unit::BlinkLeft,
        Unit::BlinkRight,
    ];

    pub fn name(self) -> &'static str {
        UNITS[Unit::ALL.iter().position(|&u| u == self).expect("listed")]
    }
}

/// Lip region weight: 1 at the mouth's centre, 0 past the corners (not squared, so the
/// corners still take half).
fn lips(l: &Layout, x0: f32, y0: f32) -> f32 {
    let r2 = (x0 / (l.mouth_half * 1.4)).powi(2) + ((y0 - MOUTH_Y) / 0.014).powi(2);
    (1.0 - r2).max(0.0)
}

/// Lip opening: upper-lip rows up to 10 mm above the line move up by `up`, lower-lip rows
/// down to 12 mm below it by `down`, both shaped by the mouth profile (0 at the corners).
fn open(l: &Layout, v: &FaceVertex, up: f32, down: f32) -> f32 {
    let g = l.mouth_bump(v.x0);
    if v.mouth_up {
        up * g * (1.0 - ss(MOUTH_Y, MOUTH_Y + 0.010, v.y0))
    } else {
        -down * g * ss(MOUTH_Y - 0.012, MOUTH_Y, v.y0)
    }
}

/// The offset unit `u` adds at vertex `v` (at weight 1).
pub(crate) fn offset(u: Unit, v: &FaceVertex, l: &Layout) -> Offset {
    let (x0, y0) = (v.x0, v.y0);
    let (ax, sx) = (x0.abs(), x0.signum());
    let left = x0 > 0.0;
    let mut d = Vec2::ZERO;
    let mut dz = 0.0;
    let mut jaw = 0.0;
    match u {
        Unit::BrowInnerRaiser => {
            let w = ell(ax, y0, 0.013, EYE_Y + 0.021, 0.017, 0.016);
            d.y = 0.005 * w;
            dz = 0.0005 * w;
        }
        Unit::BrowOuterRaiser => {
            let w = ell(ax, y0, 0.042, EYE_Y + 0.020, 0.017, 0.016);
            d.y = 0.005 * w;
        }
        Unit::BrowLowerer => {
            let w = ell(ax, y0, 0.022, EYE_Y + 0.019, 0.021, 0.016);
            d = Vec2::new(-sx * 0.003 * w, -0.0035 * w);
            dz = 0.0015 * ell(ax, y0, 0.0, EYE_Y + 0.013, 0.010, 0.010);
        }
        Unit::UpperLidRaiser => {
            if v.lid_up {
                d.y = 0.0022 * l.eye_bump(ax, true) * l.lid_fall(v);
            }
        }
        Unit::CheekRaiser => {
            let w = ell(ax, y0, 0.037, 1.627, 0.020, 0.016);
            d.y = 0.004 * w;
            dz = 0.0025 * w;
            if !v.lid_up {
                d.y += 0.0015 * l.eye_bump(ax, false) * l.lid_fall(v);
            }
        }
        Unit::NoseWrinkler => {
            d.y = 0.003 * ell(ax, y0, 0.0, 1.638, 0.017, 0.026);
            dz = 0.0015 * ell(ax, y0, 0.009, 1.652, 0.007, 0.008);
            if v.mouth_up {
                d.y += 0.0015 * ell(ax, y0, 0.0, MOUTH_Y + 0.004, 0.022, 0.012);
            }
            d.y -= 0.0015 * ell(ax, y0, 0.012, EYE_Y + 0.019, 0.012, 0.010);
        }
        Unit::UpperLipRaiser => {
            if v.mouth_up {
                let w = ell(ax, y0, 0.0, MOUTH_Y, 0.030, 0.020);
                d.y = 0.004 * w;
                dz = 0.001 * w;
            }
        }
        Unit::LipCornerPullerLeft | Unit::LipCornerPullerRight => {
            let s = if u == Unit::LipCornerPullerLeft { 1.0 } else { -1.0 };
            if (x0 > 0.0) == (s > 0.0) {
                let w = ell(x0, y0, s * l.mouth_half, MOUTH_Y, 0.021, 0.018);
                let c = ell(x0, y0, s * 0.035, 1.622, 0.016, 0.014);
                d = Vec2::new(s * 0.006 * w, 0.005 * w + 0.002 * c);
                dz = -0.001 * w + 0.002 * c;
            }
        }
        Unit::LipCornerDepressor => {
            let w = ell(ax, y0, l.mouth_half, MOUTH_Y - 0.003, 0.017, 0.017);
            d = Vec2::new(sx * 0.001 * w, -0.005 * w);
        }
        Unit::LipPucker => {
            let w = lips(l, x0, y0);
            d.x = -0.55 * x0 * w;
            dz = 0.009 * w * w;
        }
        Unit::LipStretcher => {
            let w = lips(l, x0, y0);
            d = Vec2::new(0.45 * x0 * w, -0.001 * w);
            dz = -0.0015 * w;
        }
        Unit::LipFunneler => {
            let w = lips(l, x0, y0);
            d = Vec2::new(-0.25 * x0 * w, open(l, v, 0.003, 0.003));
            dz = 0.006 * w * w;
        }
        Unit::LipsPart => {
            d.y = open(l, v, 0.0025, 0.0035);
        }
        Unit::JawDrop => {
            if !v.mouth_up {
                let g = l.mouth_bump(x0);
                let w = (((MOUTH_Y - y0) + 0.010 * g) / 0.010).clamp(0.0, 1.0);
                let k = w * (1.0 - ss(0.030, 0.052, ax));
                jaw = super::JAW_ANGLE * k;
                // The skin drapes forward over the opening jaw (and keeps off the head).
                dz = 0.003 * k;
            }
        }
        Unit::BlinkLeft | Unit::BlinkRight => {
            if v.lid_up && left == (u == Unit::BlinkLeft) && ax > EYE_X * 0.25 {
                d.y = -l.eye_opening(ax) * l.lid_fall(v);
            }
        }
    }
    Offset { d: d * v.fade, dz: dz * v.fade, jaw: jaw * v.fade }
}
