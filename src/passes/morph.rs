//! Morph targets on the GPU: the per-character tables the skin pass's morph stage reads
//! (shaders/skin.wgsl, `apply_morphs`), and the per-frame compacted list of active targets.
//! Oracle: [`crate::anim::morph::morph_primitive`].
//!
//! Targets are numbered over the character's primitives (primitive p's target k is
//! `prim_base[p] + k`), so one instance has one active list whatever its primitive count.
//! Deltas are stored sparsely per (LOD, target): the vertices of that LOD the target moves,
//! renumbered into the LOD's vertex list (the deltas follow the LOD's vertex subset), ascending,
//! so the shader finds a vertex by a range test and a binary search. A LOD whose vertices
//! the target does not reach has an empty record and costs a range test.

use super::character::{LodMeshes, LOD_LEVELS};
use super::types::{MorphActiveGpu, MorphDeltaGpu};
use crate::anim::morph::{compact, ActiveTarget};
use crate::asset::{Model, MorphTarget};

/// The facial LOD by default: morph targets are evaluated at LOD0 and LOD1; coarser LODs
/// keep the base shape (the built-in's face is detail up to LOD1, `asset::Detail`).
pub const DEFAULT_MORPH_LOD: u32 = 1;

/// Words per (LOD, target) record in the morph index: first and last LOD vertex, first entry,
/// entry count.
pub const RECORD_WORDS: usize = 4;

/// The morph index starts with, per LOD, the first and last LOD vertex any target moves
/// (`RANGE_WORDS` words in all): a vertex outside skips the stage at one test (on the
/// built-in, the whole body). The records follow (`RECORDS` in shaders/skin.wgsl).
pub const RANGE_WORDS: usize = 2 * LOD_LEVELS;

/// How a character's targets are numbered over its primitives.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct TargetNumbering {
    /// Targets over all primitives (0: the character has none).
    pub targets: u32,
    /// Per primitive, the number of its first target.
    pub prim_base: Vec<u32>,
}

impl TargetNumbering {
    pub fn new(model: &Model) -> TargetNumbering {
        let mut prim_base = Vec::with_capacity(model.primitives.len());
        let mut targets = 0u32;
        for p in &model.primitives {
            prim_base.push(targets);
            targets += p.morphs.len() as u32;
        }
        TargetNumbering { targets, prim_base }
    }

    /// Append one instance's active targets (weights per primitive, one per target; a shorter
    /// or empty list: the rest 0) to `out`, in ascending target order; returns (first, count)
    /// for its `InstanceGpu::morph_first` and `morph_count`.
    pub fn push_active(&self, weights: &[Vec<f32>], out: &mut Vec<MorphActiveGpu>) -> (u32, u32) {
        let first = out.len() as u32;
        let mut active: Vec<ActiveTarget> = Vec::new();
        for (p, w) in weights.iter().enumerate().take(self.prim_base.len()) {
            let next = self.prim_base.get(p + 1).copied().unwrap_or(self.targets);
            let n = (next - self.prim_base[p]) as usize;
            compact(&w[..w.len().min(n)], &mut active);
            let base = self.prim_base[p];
            out.extend(active.iter().map(|a| MorphActiveGpu { target_index: base + a.target, weight: a.weight }));
        }
        (first, out.len() as u32 - first)
    }
}

/// A character's morph targets packed for the skin pass.
#[derive(Clone, Debug, Default)]
pub struct MorphTables {
    pub numbering: TargetNumbering,
    /// Per LOD the range any target moves ([`RANGE_WORDS`]), records (LOD_LEVELS x targets x
    /// [`RECORD_WORDS`]), then each entry's LOD vertex from [`MorphTables::vertex_base`].
    pub index: Vec<u32>,
    /// One per entry, in the order of the vertex lists.
    pub deltas: Vec<MorphDeltaGpu>,
    /// Entries per LOD (vertices touched by all targets together, counted per target).
    pub entries: [u32; LOD_LEVELS],
}

impl MorphTables {
    /// Where the vertex lists start in `index`.
    pub fn vertex_base(&self) -> u32 {
        (RANGE_WORDS + LOD_LEVELS * self.numbering.targets as usize * RECORD_WORDS) as u32
    }

    /// Tables for `model`'s LODs as `lods` packed them.
    pub fn new(model: &Model, lods: &LodMeshes) -> MorphTables {
        let numbering = TargetNumbering::new(model);
        let targets = numbering.targets;
        let mut t = MorphTables { numbering, ..Default::default() };
        if targets == 0 {
            return t;
        }
        let mut records = vec![0u32; RANGE_WORDS + LOD_LEVELS * targets as usize * RECORD_WORDS];
        for l in 0..LOD_LEVELS {
            records[2 * l..2 * l + 2].copy_from_slice(&[1, 0]); // empty until a target reaches it
        }
        let mut vertices = Vec::new();
        for (l, sources) in lods.sources.iter().enumerate().take(LOD_LEVELS) {
            // Per primitive: (its vertex, LOD vertex) pairs of this level, from LOD0's
            // primitive only (an authored MSFT_lod level brings its own vertices, which have
            // no targets here: it keeps the base shape).
            let mut per_prim: Vec<Vec<(u32, u32)>> = vec![Vec::new(); model.primitives.len()];
            for (i, s) in sources.iter().enumerate() {
                if s.authored_level == 0 {
                    per_prim[s.prim as usize].push((s.vertex, i as u32));
                }
            }
            for (p, prim) in model.primitives.iter().enumerate() {
                let pairs = &mut per_prim[p];
                pairs.sort_unstable();
                for (k, m) in prim.morphs.iter().enumerate() {
                    let g = (t.numbering.prim_base[p] + k as u32) as usize;
                    let mut entries: Vec<(u32, MorphDeltaGpu)> = Vec::new();
                    for (e, &v) in m.vertices.iter().enumerate() {
                        if let Ok(at) = pairs.binary_search_by_key(&v, |&(pv, _)| pv) {
                            entries.push((pairs[at].1, delta(m, e)));
                        }
                    }
                    entries.sort_unstable_by_key(|&(lv, _)| lv);
                    let r = RANGE_WORDS + (l * targets as usize + g) * RECORD_WORDS;
                    let (lo, hi) = match (entries.first(), entries.last()) {
                        (Some(a), Some(b)) => (a.0, b.0),
                        _ => (1, 0), // empty: no vertex passes lo <= vi <= hi
                    };
                    if lo <= hi {
                        let (ulo, uhi) = (records[2 * l], records[2 * l + 1]);
                        let empty = ulo > uhi;
                        records[2 * l] = if empty { lo } else { ulo.min(lo) };
                        records[2 * l + 1] = if empty { hi } else { uhi.max(hi) };
                    }
                    records[r..r + RECORD_WORDS].copy_from_slice(&[
                        lo,
                        hi,
                        vertices.len() as u32,
                        entries.len() as u32,
                    ]);
                    t.entries[l] += entries.len() as u32;
                    for (lv, d) in entries {
                        vertices.push(lv);
                        t.deltas.push(d);
                    }
                }
            }
        }
        t.index = records;
        t.index.extend_from_slice(&vertices);
        t
    }

    /// Bytes the tables take on the GPU.
    pub fn bytes(&self) -> u64 {
        (self.index.len() * 4 + self.deltas.len() * std::mem::size_of::<MorphDeltaGpu>()) as u64
    }
}

fn delta(m: &MorphTarget, e: usize) -> MorphDeltaGpu {
    let p = m.positions[e];
    let n = m.normals.get(e).copied().unwrap_or_default();
    let t = m.tangents.get(e).copied().unwrap_or_default();
    MorphDeltaGpu { px: p.x, py: p.y, pz: p.z, nx: n.x, ny: n.y, nz: n.z, tx: t.x, ty: t.y, tz: t.z }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::passes::character::build_lods;

    /// Every record's vertex list is ascending and within [first, last]; every entry maps
    /// back to a vertex of the target's entries with the same delta; the LOD0 entries count
    /// is the sum of the targets' sizes (LOD0 holds every vertex).
    #[test]
    fn tables_follow_each_lod_subset() {
        let model = crate::asset::builtin::build_humanoid();
        let lods = build_lods(&model, &crate::asset::lod::DEFAULT_LOD_RATIOS);
        let t = MorphTables::new(&model, &lods);
        let all: usize = model.primitives.iter().flat_map(|p| &p.morphs).map(|m| m.vertices.len()).sum();
        let targets = t.numbering.targets as usize;
        assert!(targets >= 17, "the built-in face has its units");
        assert_eq!(t.entries[0] as usize, all);
        // The face is detail up to LOD1: LOD2 and LOD3 have no face vertices to move.
        assert!(t.entries[1] > 0, "LOD1 keeps part of the face");
        let vb = t.vertex_base() as usize;
        for l in 0..LOD_LEVELS {
            let (ulo, uhi) = (t.index[2 * l], t.index[2 * l + 1]);
            for g in 0..targets {
                let r = RANGE_WORDS + (l * targets + g) * RECORD_WORDS;
                let [lo, hi, first, count] = [t.index[r], t.index[r + 1], t.index[r + 2], t.index[r + 3]];
                let list = &t.index[vb + first as usize..vb + (first + count) as usize];
                assert!(list.windows(2).all(|w| w[0] < w[1]), "LOD{l} target {g}: not ascending");
                assert!(list.iter().all(|&v| lo <= v && v <= hi && ulo <= v && v <= uhi));
                for (j, &lv) in list.iter().enumerate() {
                    let s = lods.sources[l][lv as usize];
                    let prim = &model.primitives[s.prim as usize];
                    let k = g - t.numbering.prim_base[s.prim as usize] as usize;
                    let m = &prim.morphs[k];
                    let e = m.vertices.binary_search(&s.vertex).expect("entry of a vertex the target moves");
                    assert_eq!(t.deltas[first as usize + j].px, m.positions[e].x);
                }
            }
        }
    }

    #[test]
    fn active_list_numbers_targets_over_primitives() {
        let t = TargetNumbering { targets: 5, prim_base: vec![0, 2] };
        let mut out = Vec::new();
        let (f, n) = t.push_active(&[vec![0.0, 0.5], vec![1.0, 0.0, 0.25, 9.0]], &mut out);
        assert_eq!((f, n), (0, 3));
        let got: Vec<(u32, f32)> = out.iter().map(|a| (a.target_index, a.weight)).collect();
        // The second primitive has 3 targets: its 4th weight is ignored.
        assert_eq!(got, vec![(1, 0.5), (2, 1.0), (4, 0.25)]);
    }
}
