//! Loading an asset as horde renders it: [`crate::asset::load_with`] (file formats, the
//! built-ins) with the artefacts horde bakes for it attached. It sits above both `asset` and
//! `bake`, so the importer never calls the baker.
//!
//! Today the one artefact is the built-in humanoid's normal map, baked from
//! `builtin:humanoid-high` (crate::bake), cached on disk after the first use and identical on
//! every run.

use crate::asset::{LoadOptions, Model};
use crate::error::{usage, Result};

/// Size of the built-in humanoid's baked normal map (texels per side).
pub const BUILTIN_NORMAL_MAP_SIZE: u32 = 1024;

/// [`load_asset_with`] with default [`LoadOptions`].
pub fn load_asset(source: &str) -> Result<Model> {
    load_asset_with(source, &LoadOptions::default())
}

/// Load `source` (`builtin:...`, a `.glb` / `.gltf` path, a `.bvh`) with its baked artefacts.
pub fn load_asset_with(source: &str, opts: &LoadOptions) -> Result<Model> {
    let mut m = crate::asset::load_with(source, opts)?;
    if source == "builtin:humanoid" {
        attach_builtin_normal_map(&mut m)?;
    }
    Ok(m)
}

/// Give the built-in humanoid (as `asset::builtin` builds it) its baked normal map.
pub fn attach_builtin_normal_map(m: &mut Model) -> Result<()> {
    let tex = crate::bake::cached_builtin_normal_map(BUILTIN_NORMAL_MAP_SIZE)
        .map_err(|e| usage(format!("builtin:humanoid: normal map: {e}")))?;
    m.textures.push(tex);
    let mat = &mut m.materials[0];
    mat.normal_texture = Some(m.textures.len() - 1);
    mat.normal_scale = 1.0;
    Ok(())
}
