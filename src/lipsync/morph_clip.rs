//! The lip-sync clip as a model's animation: one glTF-style morph-weights channel
//! ([`crate::asset::MorphWeightsChannel`], LINEAR, the clip's key times) on the mesh whose
//! morph targets carry the clip's channel names (the built-in face's units, or the targets a
//! `--map` names), what `horde lipsync --out OUT.glb` writes through `asset::export`.

use super::{err, Clip, Result};
use crate::asset::{self, Interpolation, Model, MorphWeightsChannel};

/// `clip` as an animation named `name` of `model`, on the first primitive that has a morph
/// target named as each of the clip's channels (their mesh node is added to the skeleton when
/// the model has none: [`asset::export::mesh_node`]). Targets the clip does not name keep
/// the primitive's default weight at every key. Key times are rounded to f32, as glTF stores
/// them. No such primitive is an error naming the model and the missing targets.
pub fn morph_clip(clip: &Clip, model: &mut Model, name: &str) -> Result<asset::Clip> {
    let has = |p: &asset::Primitive, n: &str| p.morphs.iter().any(|m| m.name == n);
    let Some(pi) = model.primitives.iter().position(|p| clip.names.iter().all(|n| has(p, n))) else {
        let best = model.primitives.iter().max_by_key(|p| clip.names.iter().filter(|n| has(p, n)).count());
        let missing: Vec<&str> =
            clip.names.iter().filter(|n| best.is_none_or(|p| !has(p, n))).map(String::as_str).collect();
        return err(format!(
            "{}: no mesh has morph targets named as the clip's channels (missing: {})",
            model.source,
            missing.join(", ")
        ));
    };
    let p = &model.primitives[pi];
    let mut defaults = p.morph_weights.clone();
    defaults.resize(p.morphs.len(), 0.0);
    let column: Vec<Option<usize>> = p.morphs.iter().map(|m| clip.names.iter().position(|n| *n == m.name)).collect();
    let mut values = Vec::with_capacity(clip.times.len() * column.len());
    for row in &clip.weights {
        values.extend(column.iter().zip(&defaults).map(|(c, &d)| c.map_or(d, |c| row[c])));
    }
    let targets = column.len() as u32;
    let source = p.source_node;
    let node = asset::export::mesh_node(model, source);
    let times: Vec<f32> = clip.times.iter().map(|&t| t as f32).collect();
    let duration = times.last().copied().unwrap_or(0.0);
    let ch = MorphWeightsChannel { node, interpolation: Interpolation::Linear, times, targets, values };
    Ok(asset::Clip { name: Some(name.into()), duration, channels: Vec::new(), morph_weights: vec![ch] })
}
