//! Tangent generation with MikkTSpace (placeholder: being written).
use super::Primitive;

/// Fill `prim.tangents` with MikkTSpace tangents (xyz unit, w = handedness +1/-1) from
/// positions, normals, uvs and indices.
pub fn generate(prim: &mut Primitive) {
    prim.tangents = vec![glam::Vec4::new(1.0, 0.0, 0.0, 1.0); prim.positions.len()];
}
