//! What the renderer is told about each character beyond its model: how many instances, and
//! how their vertices move (LBS, DQS, or baked vertex animation from some LOD on).

use crate::asset::Model;
use crate::passes::dqs::Skinning;

/// One character type of a renderer. `(&model, instances)` converts into one with LBS.
#[derive(Clone, Copy)]
pub struct CharacterSpec<'a> {
    pub model: &'a Model,
    pub instances: u32,
    pub skinning: Skinning,
}

impl<'a> From<(&'a Model, u32)> for CharacterSpec<'a> {
    fn from((model, instances): (&'a Model, u32)) -> Self {
        CharacterSpec { model, instances, skinning: Skinning::Lbs }
    }
}

impl<'a> From<&(&'a Model, u32)> for CharacterSpec<'a> {
    fn from(&(model, instances): &(&'a Model, u32)) -> Self {
        CharacterSpec { model, instances, skinning: Skinning::Lbs }
    }
}

impl<'a> From<&CharacterSpec<'a>> for CharacterSpec<'a> {
    fn from(s: &CharacterSpec<'a>) -> Self {
        *s
    }
}
