//! horde's own primitive `extras`, for the importer (a child of `gltf_import`): the
//! [`Detail`] that `asset::export` writes as `extras.hordeDetail = {"firstIndex": I,
//! "lastLod": L}` (glTF has no field for "these triangles are drawn only up to LOD L"), so
//! the built-in's face stays detail up to LOD1 after export-builtin and import. Files from
//! other tools have no such key and get `None`.

use super::Ctx;
use crate::asset::export::DETAIL_EXTRAS;
use crate::asset::{Detail, Result};

impl<'a> Ctx<'a> {
    /// The primitive's [`Detail`] from its extras, checked against its `indices` (a whole
    /// number of triangles, inside the list) and LOD range (0 to 3); a malformed one is an
    /// error naming the primitive.
    pub(super) fn read_detail(&self, prim: &gltf::Primitive, label: &str, indices: usize) -> Result<Option<Detail>> {
        let Some(raw) = prim.extras() else { return Ok(None) };
        let Ok(v) = serde_json::from_str::<serde_json::Value>(raw.get()) else { return Ok(None) };
        let Some(d) = v.get(DETAIL_EXTRAS) else { return Ok(None) };
        let field = |k: &str| d.get(k).and_then(|x| x.as_u64()).and_then(|x| u32::try_from(x).ok());
        let bad = |why: &str| self.err(format!("{label}: extras.{DETAIL_EXTRAS} {d} {why}"));
        let (Some(first_index), Some(last_lod)) = (field("firstIndex"), field("lastLod")) else {
            return Err(bad("needs whole numbers firstIndex and lastLod"));
        };
        if !first_index.is_multiple_of(3) || first_index as usize > indices {
            return Err(bad(&format!("is not a triangle boundary inside the {indices} indices")));
        }
        if last_lod > 3 {
            return Err(bad("has lastLod past LOD3"));
        }
        Ok(Some(Detail { first_index, last_lod }))
    }
}
