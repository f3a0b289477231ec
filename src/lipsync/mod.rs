//! Lip sync: a spoken line to a clip of face muscle-unit weights.
//!
//! The pipeline, one submodule a step:
//! - [`phonemes`]: timed phonemes from a timing file or a Papagayo/Moho switch file;
//! - [`espeak`]: timed phonemes and the matching audio from text, through the espeak-ng
//!   library (loaded at run time);
//! - [`visemes`]: phonemes to the 15 visemes by the table in `data/lipsync/visemes.toml`;
//! - [`coart`]: visemes to unit weights by `data/lipsync/units.toml`, with coarticulation
//!   (overlap, bilabial closure, anticipated rounding), sampled into a [`Clip`];
//! - [`wav`]: reading and writing WAV, and the amplitude fallback for audio alone;
//! - [`clip`]: the clip, its JSON form and the `--map` file that renames units;
//! - [`morph_clip`]: the clip as a model's morph-weights animation (for `--out OUT.glb`).
//!
//! No Vulkan and nothing above `asset` is used: this sits beside `anim` at the bottom of the
//! layers, and `jobs::lipsync` drives it.

pub mod clip;
pub mod coart;
pub mod espeak;
pub mod morph_clip;
pub mod phonemes;
pub mod visemes;
pub mod wav;

#[cfg(test)]
mod tests;

pub use clip::{Clip, UnitMap};
pub use coart::Coarticulation;
pub use morph_clip::morph_clip;
pub use phonemes::{Alphabet, Phoneme};
pub use visemes::{Viseme, VisemeKey, VisemeTable};

/// The face muscle units, in the order the clip's channels take by default: the built-in
/// face's morph targets, one per unit and so named (one list serves both).
pub const UNITS: &[&str] = crate::asset::builtin::face::UNITS;

/// Index of a unit in [`UNITS`].
pub fn unit_index(name: &str) -> Option<usize> {
    UNITS.iter().position(|&u| u == name)
}

/// Weights of every unit, indexed as [`UNITS`].
pub type UnitWeights = [f32; UNITS.len()];

/// What went wrong, in one line naming the file (and line) or the flag.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct LipsyncError(pub String);

pub type Result<T> = std::result::Result<T, LipsyncError>;

pub(crate) fn err<T>(msg: impl Into<String>) -> Result<T> {
    Err(LipsyncError(msg.into()))
}

/// Timed phonemes to a clip: visemes by `table`, gaps and the tail up to `duration` filled
/// with silence, unit weights by `coart`, sampled at `fps` (and at each closure's edges).
pub fn clip_from_phonemes(
    phonemes: &[Phoneme],
    alphabet: Alphabet,
    duration: f64,
    fps: f64,
    table: &VisemeTable,
    coart: &Coarticulation,
    source: &str,
) -> Result<Clip> {
    let keys = table.keys(phonemes, alphabet, duration, source)?;
    Ok(coart.clip(&keys, duration, fps))
}
