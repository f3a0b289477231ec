//! How a renderer culls and chooses levels: [`CullOptions`] (frustum, LOD thresholds and
//! hysteresis, animation LOD, the pool, the facial LOD, impostors, the draw probe) and the
//! impostor size derived from an atlas.

/// Default skinned-vertex pool per character when LOD selection is on: 32 Mi vertices
/// (640 MiB). (64 Mi until the built-in got its face: two crowds of 10,000 at LOD0 then
/// needed 2.2 GiB, over lavapipe's 2 GiB heap; far crowds are mostly LOD2/3, and a pool that
/// runs short demotes instances, it does not fail.)
pub const DEFAULT_POOL_VERTICES: u64 = 32 << 20;

/// How the cull_lod pass behaves.
#[derive(Clone, Copy, Debug)]
pub struct CullOptions {
    /// Skip instances whose animated bounding sphere is outside the view frustum.
    pub frustum: bool,
    /// Choose LOD1..3 by projected size; off: every instance at LOD0.
    pub lod: bool,
    /// Projected bounding-sphere radius in pixels above which LOD0, LOD1, LOD2 are used;
    /// None: derived per character from the simplifier's errors so that a LOD is used only
    /// where its error projects to at most `lod_error_px` pixels.
    pub lod_px: Option<[f32; 3]>,
    /// Largest screen-space simplification error, in pixels, for derived thresholds.
    pub lod_error_px: f32,
    /// Fraction a size must pass a LOD boundary by before the LOD changes.
    pub hysteresis: f32,
    /// Animation LOD: an instance at LOD l resamples its clips every `anim_every[l]` frames,
    /// staggered (1: every frame); in between it keeps its last local pose.
    pub anim_every: [u32; 4],
    /// Skinned-vertex pool size in vertices; None: enough for every instance at LOD0 when
    /// LOD is off, else min(that, [`DEFAULT_POOL_VERTICES`]).
    pub pool_vertices: Option<u64>,
    /// The facial LOD: morph targets are applied at LOD0..=morph_lod; coarser LODs draw the
    /// base shape (their vertices skip the morph stage).
    pub morph_lod: u32,
    /// Draw instances below the impostor size as impostors, for characters given an atlas
    /// ([`CharacterSpec::impostor`]); needs `lod`.
    pub impostors: bool,
    /// Projected radius in pixels (the LOD measure) at or below which an instance is an
    /// impostor; None: derived per character from its atlas (see [`impostor_threshold`]).
    pub impostor_px: Option<f32>,
    /// What the mesh draw runs (a measurement aid; `Full` is the real pass).
    pub draw_probe: crate::passes::draw::DrawProbe,
}

impl Default for CullOptions {
    fn default() -> Self {
        CullOptions {
            frustum: true,
            lod: true,
            lod_px: None,
            lod_error_px: 1.0,
            hysteresis: 0.1,
            anim_every: [1, 1, 2, 4],
            pool_vertices: None,
            morph_lod: crate::passes::morph::DEFAULT_MORPH_LOD,
            impostors: true,
            impostor_px: None,
            draw_probe: crate::passes::draw::DrawProbe::Full,
        }
    }
}

impl CullOptions {
    /// Everything drawn at LOD0, nothing culled: the path before LOD and culling existed.
    pub fn off() -> Self {
        CullOptions { frustum: false, lod: false, anim_every: [1; 4], ..Default::default() }
    }

    /// Thresholds for a character whose LOD1..3 have relative errors `errors` (fraction of
    /// the mesh extent, about its bounding diameter): LOD l+1 is allowed once its error,
    /// error * 2 r pixels on a sphere of projected radius r, is at most `lod_error_px`.
    pub fn thresholds(&self, errors: [f32; 3]) -> [f32; 3] {
        self.lod_px.unwrap_or_else(|| errors.map(|e| self.lod_error_px / (2.0 * e.max(1e-6))))
    }

    /// The impostor size of a character with atlas `atlas` whose LOD radius (model space) is
    /// `lod_radius`: `impostor_px`, else [`impostor_threshold`].
    pub fn impostor_size(&self, atlas: &crate::anim::impostor::ImpostorAtlas, lod_radius: f32) -> f32 {
        self.impostor_px.unwrap_or_else(|| impostor_threshold(atlas, lod_radius))
    }

    pub(super) fn pool(&self, n: u64, lod0_vertices: u64) -> u64 {
        let all = n * lod0_vertices;
        self.pool_vertices.unwrap_or(if self.lod { all.min(DEFAULT_POOL_VERTICES) } else { all }).max(1)
    }
}

/// The derived impostor size, in the LOD measure (projected pixels of the LOD radius): the
/// largest size at which the atlas is not magnified, one texel per pixel or more (`cell / 2`
/// pixels for the cell's half-size `atlas.radius`), the impostor's counterpart of a LOD's
/// error bound. Above a LOD threshold it takes that LOD's band (the frame constants keep the
/// thresholds ordered).
pub fn impostor_threshold(atlas: &crate::anim::impostor::ImpostorAtlas, lod_radius: f32) -> f32 {
    let r = if lod_radius > 0.0 { lod_radius } else { atlas.radius };
    atlas.layout.cell as f32 * 0.5 * r / atlas.radius.max(1e-6)
}
