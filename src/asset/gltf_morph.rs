//! glTF morph targets (blend shapes) for the importer: a primitive's POSITION / NORMAL /
//! TANGENT deltas (sparse accessors included: [`Ctx::floats`] applies them), stored sparsely
//! as the vertices each target moves; the mesh's default `weights`, overridden by the node's;
//! `extras.targetNames`; and animation channels with path `weights`. A child of
//! `gltf_import` (it reads the importer's context).
//!
//! glTF 2.0, 3.7.2.2 "Morph Targets": a target holds per-vertex displacements of the
//! primitive's attributes, and `v = base + sum_k w_k * delta_k`. Every primitive of a mesh
//! has the same targets, and the weights are per mesh (or per node that instantiates it).

use super::{mesh_label, Ctx};
use crate::asset::{Interpolation, MorphTarget, MorphWeightsChannel, Primitive, Result, MAX_MORPH_TARGETS};
use glam::Vec3;
use gltf::accessor::Dimensions;

/// Target names from a mesh's `extras.targetNames` (the de-facto convention Blender and
/// three.js use; glTF itself has no field for them).
fn target_names(mesh: &gltf::Mesh) -> Vec<String> {
    let Some(raw) = mesh.extras() else { return Vec::new() };
    let Ok(v) = serde_json::from_str::<serde_json::Value>(raw.get()) else { return Vec::new() };
    let names = v.get("targetNames").and_then(|n| n.as_array());
    names.map(|a| a.iter().map(|n| n.as_str().unwrap_or_default().to_string()).collect()).unwrap_or_default()
}

/// How many morph targets a mesh has: its first primitive's (the spec requires the same
/// number on every primitive; [`Ctx::read_morphs`] checks each against it).
pub(super) fn mesh_targets(mesh: &gltf::Mesh) -> usize {
    mesh.primitives().next().map_or(0, |p| p.morph_targets().count())
}

impl<'a> Ctx<'a> {
    /// The morph targets of `prim` into `p.morphs`, and the default weights into
    /// `p.morph_weights` (the node's `weights` when it has them, else the mesh's, else 0).
    /// Runs after tangents, so that vertices the importer split (`p.file_vertex`) take their
    /// file vertex's deltas. NORMAL deltas are used only when the normals came from the file,
    /// TANGENT deltas only when the tangents did (deltas of an attribute horde generated
    /// would displace something the file never had).
    pub(super) fn read_morphs(
        &self,
        node: &gltf::Node,
        mesh: &gltf::Mesh,
        prim: &gltf::Primitive,
        label: &str,
        file_vertices: usize,
        p: &mut Primitive,
    ) -> Result<()> {
        let count = prim.morph_targets().count();
        if count == 0 {
            return Ok(());
        }
        if count > MAX_MORPH_TARGETS {
            let msg = format!("{label} has {count} morph targets; the limit is {MAX_MORPH_TARGETS}");
            return Err(self.err(msg));
        }
        let want = mesh_targets(mesh);
        if count != want {
            let msg = format!("{label} has {count} morph targets but the mesh's first primitive has {want}");
            return Err(self.err(msg));
        }
        let normals_from_file = p.attributes.iter().any(|a| a == "NORMAL");
        let tangents_from_file = p.attributes.iter().any(|a| a == "TANGENT");
        let names = target_names(mesh);
        for (k, target) in prim.morph_targets().enumerate() {
            let what = |attr: &str| format!("{label} morph target {k} {attr}");
            let read = |acc: Option<gltf::Accessor>, attr: &str| -> Result<Option<Vec<f32>>> {
                let Some(acc) = acc else { return Ok(None) };
                if acc.count() != file_vertices {
                    let msg = format!("{} has {} elements but POSITION has {file_vertices}", what(attr), acc.count());
                    return Err(self.err(msg));
                }
                // Morph target data may be float or normalized integers (spec 3.7.2.2).
                self.floats(&acc, Dimensions::Vec3, &what(attr), true).map(Some)
            };
            let pos = read(target.positions(), "POSITION")?;
            let nrm = read(target.normals(), "NORMAL")?.filter(|_| normals_from_file);
            let tan = read(target.tangents(), "TANGENT")?.filter(|_| tangents_from_file);
            let name = names.get(k).cloned().filter(|n| !n.is_empty());
            // Without targetNames, the POSITION accessor's name (what exporters such as the
            // one that wrote AnimatedMorphCube leave there).
            let name = name.or_else(|| target.positions().and_then(|a| a.name().map(String::from)));
            let mut m = MorphTarget { name: name.unwrap_or_default(), ..Default::default() };
            let at =
                |d: &Option<Vec<f32>>, fv: usize| d.as_ref().map_or(Vec3::ZERO, |d| Vec3::from_slice(&d[3 * fv..]));
            for v in 0..p.positions.len() {
                let fv = p.file_vertex_of(v as u32) as usize;
                let (dp, dn, dt) = (at(&pos, fv), at(&nrm, fv), at(&tan, fv));
                if dp == Vec3::ZERO && dn == Vec3::ZERO && dt == Vec3::ZERO {
                    continue;
                }
                m.vertices.push(v as u32);
                m.positions.push(dp);
                if nrm.is_some() {
                    m.normals.push(dn);
                }
                if tan.is_some() {
                    m.tangents.push(dt);
                }
            }
            p.morphs.push(m);
        }
        let (weights, whose) = match (node.weights(), mesh.weights()) {
            (Some(w), _) => (w, format!("node {}", node.index())),
            (None, Some(w)) => (w, mesh_label(mesh)),
            (None, None) => (&[][..], String::new()),
        };
        if weights.is_empty() {
            p.morph_weights = vec![0.0; count];
        } else if weights.len() != count {
            let msg = format!("{whose} has {} morph weights for {label}'s {count} targets", weights.len());
            return Err(self.err(msg));
        } else if let Some(w) = weights.iter().find(|w| !w.is_finite()) {
            return Err(self.err(format!("{whose} has a non-finite morph weight {w}")));
        } else {
            p.morph_weights = weights.to_vec();
        }
        let moved: usize = p.morphs.iter().map(|m| m.vertices.len()).sum();
        p.attributes.push(format!("{count} morph targets ({moved} vertex deltas)"));
        Ok(())
    }

    /// An animation channel with path `weights` on skeleton node `node` (file node `file`):
    /// `targets` weights per key (three times that for CUBICSPLINE), checked against the
    /// mesh's target count.
    pub(super) fn weights_channel(
        &self,
        ch: &gltf::animation::Channel,
        node: u32,
        interpolation: Interpolation,
        times: Vec<f32>,
        what: &str,
    ) -> Result<MorphWeightsChannel> {
        let target = ch.target().node();
        let targets = target.mesh().map_or(0, |m| mesh_targets(&m));
        if targets == 0 {
            let has = if target.mesh().is_some() { "whose mesh has no morph targets" } else { "which has no mesh" };
            let msg = format!("{what} animates the morph weights of node {}, {has}", target.index());
            return Err(self.err(msg));
        }
        // Weights may be float or normalized integers (spec 3.11, animation samplers).
        let values = self.floats(&ch.sampler().output(), Dimensions::Scalar, &format!("{what} output"), true)?;
        let per_key = if interpolation == Interpolation::CubicSpline { 3 } else { 1 };
        let keys = times.len();
        if values.len() != keys * targets * per_key {
            let per = if per_key == 3 { " x 3 (CUBICSPLINE: in-tangent, value, out-tangent)" } else { "" };
            let msg = format!(
                "{what} output: {} morph weights for {keys} keys x {targets} targets{per} = {}",
                values.len(),
                keys * targets * per_key
            );
            return Err(self.err(msg));
        }
        Ok(MorphWeightsChannel { node, interpolation, times, targets: targets as u32, values })
    }
}

#[cfg(test)]
#[path = "gltf_morph_tests.rs"]
mod tests;
