//! What the renderer is told about each character beyond its model: how many instances, and
//! how their vertices move (LBS, DQS, or baked vertex animation from some LOD on).

use crate::anim::explicit::VertexAnim;
use crate::anim::impostor::ImpostorAtlas;
use crate::asset::Model;
use crate::passes::dqs::Skinning;

/// One character type of a renderer. `(&model, instances)` converts into one with LBS and no
/// explicit LOD.
#[derive(Clone, Copy)]
pub struct CharacterSpec<'a> {
    pub model: &'a Model,
    pub instances: u32,
    /// How the skeletal LODs skin.
    pub skinning: Skinning,
    /// Baked vertex animation, played by the instances at LOD `from` and coarser.
    pub explicit: Option<Explicit<'a>>,
    /// A baked impostor atlas: instances below the impostor size are drawn from it
    /// (passes::impostor) when [`crate::frame::CullOptions::impostors`] is on.
    pub impostor: Option<&'a ImpostorAtlas>,
}

/// The explicit part of a crowd: its bake, and the first LOD that plays it (0: every LOD).
#[derive(Clone, Copy)]
pub struct Explicit<'a> {
    pub anim: &'a VertexAnim,
    pub from_lod: u32,
}

impl CharacterSpec<'_> {
    /// The first explicit LOD, or 4 (LOD_LEVELS) when none.
    pub fn explicit_from(&self) -> u32 {
        self.explicit
            .map_or(crate::passes::types::EXPLICIT_NEVER, |e| e.from_lod.min(crate::passes::types::EXPLICIT_NEVER))
    }
}

impl<'a> From<(&'a Model, u32)> for CharacterSpec<'a> {
    fn from((model, instances): (&'a Model, u32)) -> Self {
        CharacterSpec { model, instances, skinning: Skinning::Lbs, explicit: None, impostor: None }
    }
}

impl<'a> From<&(&'a Model, u32)> for CharacterSpec<'a> {
    fn from(&(model, instances): &(&'a Model, u32)) -> Self {
        CharacterSpec { model, instances, skinning: Skinning::Lbs, explicit: None, impostor: None }
    }
}

impl<'a> From<&CharacterSpec<'a>> for CharacterSpec<'a> {
    fn from(s: &CharacterSpec<'a>) -> Self {
        *s
    }
}

/// How a crowd's vertices move, as a scene or `--skinning` names it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Deserialize, serde::Serialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum SkinningMode {
    /// Linear blend skinning at every LOD.
    #[default]
    Lbs,
    /// Dual-quaternion skinning at every LOD.
    Dqs,
    /// Baked vertex animation (explicit) at every LOD: no skeleton at run time.
    Explicit,
}

impl SkinningMode {
    /// The skinning of the skeletal LODs (explicit-only crowds bake with LBS).
    pub fn skeletal(self) -> Skinning {
        match self {
            SkinningMode::Dqs => Skinning::Dqs,
            _ => Skinning::Lbs,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            SkinningMode::Lbs => "lbs",
            SkinningMode::Dqs => "dqs",
            SkinningMode::Explicit => "explicit",
        }
    }
}
