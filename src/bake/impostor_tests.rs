//! Tests of the impostor baker on the built-in humanoid (no normal map: the bare
//! `asset::builtin` model, so no normal-map bake runs): determinism, the file, coverage
//! against the oracle's vertices, orientation, props, the normal map, errors.

use super::impostor::*;
use super::impostor_raster::CellView;
use crate::anim::impostor::{view_basis, ImpostorAtlas, ImpostorLayout};
use crate::anim::{self, Layer, SkinnedVertices};
use crate::asset::{self, Model, Texture, Transform};
use glam::{Mat4, Vec3};
use std::path::Path;
use std::sync::OnceLock;

fn model() -> &'static Model {
    static M: OnceLock<Model> = OnceLock::new();
    M.get_or_init(asset::builtin::build_humanoid)
}

fn opts(yaws: u32, pitches: &[f32], phases: u32, cell: u32, clips: &[&str]) -> ImpostorOptions {
    ImpostorOptions {
        layout: ImpostorLayout { yaws, pitches: pitches.to_vec(), phases, cell },
        clips: clips.iter().map(|c| c.to_string()).collect(),
        budget_mib: 32.0,
    }
}

fn small() -> ImpostorOptions {
    opts(4, &[0.0, 30.0], 4, 16, &["walk"])
}

fn bake_it(m: &Model, o: &ImpostorOptions) -> ImpostorAtlas {
    bake(m, o, &mut |_, _| {}).unwrap()
}

/// One cell's texels (RGBA8) of one image.
fn cell_of(a: &ImpostorAtlas, img: &[u8], e: u32, f: u32, p: usize, j: u32) -> Vec<[u8; 4]> {
    let (ox, oy) = a.layout.cell_origin(e, f, p, j);
    let c = a.layout.cell;
    let mut out = Vec::new();
    for y in oy..oy + c {
        for x in ox..ox + c {
            let o = ((y * a.width + x) * 4) as usize;
            out.push(img[o..o + 4].try_into().unwrap());
        }
    }
    out
}

/// The oracle's skinned vertices (every primitive) of `clip` at `t`, as an independent pose.
fn oracle_vertices(m: &Model, clip: Option<u32>, t: f32) -> Vec<Vec3> {
    let sk = &m.skeleton;
    let mut local = vec![Transform::IDENTITY; sk.nodes.len()];
    let mut mats = vec![Mat4::IDENTITY; sk.nodes.len()];
    let mut pal = vec![Mat4::IDENTITY; sk.palette.len()];
    let layers: Vec<Layer> = clip.map(|c| Layer::new(c, t, 1.0)).into_iter().collect();
    anim::sample_blended(sk, &m.clips, &layers, &mut local);
    anim::local_to_model(sk, &local, &mut mats);
    anim::model_to_palette(sk, &mats, Mat4::IDENTITY, &mut pal);
    let mut out = SkinnedVertices::default();
    let mut v = Vec::new();
    for p in &m.primitives {
        anim::skin_primitive(p, &pal, &mut out);
        v.extend_from_slice(&out.positions);
    }
    v
}

#[test]
fn impostor_bake_is_deterministic_at_one_and_two_threads() {
    let o = small();
    let pool = |n| rayon::ThreadPoolBuilder::new().num_threads(n).build().unwrap();
    let one = pool(1).install(|| bake_it(model(), &o));
    let two = pool(2).install(|| bake_it(model(), &o));
    assert!(one.albedo.iter().any(|&b| b != 0), "an empty atlas proves nothing");
    assert_eq!(to_bytes(&one, 7), to_bytes(&two, 7));
}

#[test]
fn impostor_default_clips_are_the_locomotion_ones() {
    let m = model();
    let want: Vec<u32> = ["idle", "walk", "run"].iter().map(|c| m.find_clip(c).unwrap() as u32).collect();
    assert_eq!(clip_list(m, &[]).unwrap(), want);
    let mut other = m.clone();
    for (i, c) in other.clips.iter_mut().enumerate() {
        c.name = Some(format!("take{i}"));
    }
    assert_eq!(clip_list(&other, &[]).unwrap().len(), m.clips.len(), "no locomotion clip: every clip");
    assert_eq!(clip_list(m, &["#3".into(), "walk".into(), "walk".into()]).unwrap(), vec![3, want[1]]);
    let e = clip_list(m, &["moonwalk".into()]).unwrap_err().to_string();
    assert!(e.contains("moonwalk") && e.contains("idle"), "{e}");
}

#[test]
fn impostor_file_round_trips_bit_exact() {
    let a = bake_it(model(), &small());
    let key = fingerprint(model(), &small()).unwrap();
    let bytes = to_bytes(&a, key);
    let (b, k) = from_bytes(&bytes, Path::new("x.hia")).unwrap();
    assert_eq!(k, key);
    assert_eq!(a, b);
    assert_eq!(to_bytes(&b, k), bytes);
    // The key follows the layout and the clips, not the budget.
    let mut o = small();
    o.budget_mib = 5.0;
    assert_eq!(fingerprint(model(), &o).unwrap(), key);
    o.layout.cell = 20;
    assert_ne!(fingerprint(model(), &o).unwrap(), key);
    assert_ne!(fingerprint(model(), &opts(4, &[0.0, 30.0], 4, 16, &["run"])).unwrap(), key);
}

/// Recompute the checksum of a file whose body was edited.
fn reseal(mut b: Vec<u8>) -> Vec<u8> {
    let n = b.len() - 8;
    let sum = super::fnv1a(&b[..n]);
    b[n..].copy_from_slice(&sum.to_le_bytes());
    b
}

#[test]
fn impostor_file_truncations_flips_and_bad_fields_are_errors() {
    let a = bake_it(model(), &opts(1, &[0.0], 1, 4, &["idle"]));
    let bytes = to_bytes(&a, 1);
    let path = Path::new("tiny.hia");
    for n in 0..bytes.len() {
        let e = from_bytes(&bytes[..n], path).unwrap_err().to_string();
        assert!(e.starts_with("tiny.hia: "), "{n}: {e}");
    }
    for i in 0..bytes.len() {
        let mut b = bytes.clone();
        b[i] ^= 0x10;
        assert!(from_bytes(&b, path).is_err(), "flipped byte {i} read back");
    }
    let mut b = bytes.clone();
    b[0] = b'X';
    assert!(from_bytes(&b, path).unwrap_err().to_string().contains("magic"));
    let mut b = bytes.clone();
    b[8] = 9;
    assert!(from_bytes(&b, path).unwrap_err().to_string().contains("version 9"));
    // Fields that pass the checksum but not the checks (offsets from the format).
    let at_yaws = 20;
    let edits: [(usize, u32, &str); 5] = [
        (at_yaws, 0, "yaws 0"),
        (at_yaws + 8, 2, "cell 2"),
        (at_yaws + 12, 0x7fff_ffff, "pitches declared"),
        (at_yaws + 16, 95f32.to_bits(), "pitch 95"),
        (at_yaws + 36, 0x4000_0000, "entries"),
    ];
    for (at, v, want) in edits {
        let mut b = bytes.clone();
        b[at..at + 4].copy_from_slice(&v.to_le_bytes());
        let e = from_bytes(&reseal(b), path).unwrap_err().to_string();
        assert!(e.contains(want), "{want}: {e}");
    }
    // One image byte short, resealed: the size check, not the checksum, catches it.
    let mut b = bytes.clone();
    b.remove(bytes.len() - 9);
    let e = from_bytes(&reseal(b), path).unwrap_err().to_string();
    assert!(e.contains("image bytes"), "{e}");
}

/// Texel-space box of the covered texels of a cell: (x0, y0, x1, y1), x1 / y1 exclusive.
fn covered_box(texels: &[[u8; 4]], cell: u32) -> Option<[f32; 4]> {
    let mut b: Option<[f32; 4]> = None;
    for (k, t) in texels.iter().enumerate() {
        if t[3] < 128 {
            continue;
        }
        let (x, y) = ((k as u32 % cell) as f32, (k as u32 / cell) as f32);
        let e = b.get_or_insert([x, y, x + 1.0, y + 1.0]);
        *e = [e[0].min(x), e[1].min(y), e[2].max(x + 1.0), e[3].max(y + 1.0)];
    }
    b
}

/// In every cell (two clips' phase frames and the rest pose, four yaws, two pitches), the
/// box of the covered texels is the box of the oracle's vertices projected with the
/// contract's formulas (view_dir, view_basis, the cell square). Outwards exactly: a covered
/// texel holds samples inside the triangles, so it overlaps the vertices' box (to rounding,
/// 1e-3 texel). Inwards by at most 1.5 texels: a texel is covered when half its samples
/// are, so a side where the extreme part is wide loses up to a texel (the threshold and
/// whole texels), and a tip thinner than a texel (the waving hand seen edge-on from the
/// side, 2-3 cm against 6.5 cm texels) loses up to half a texel more. On average a side is
/// within half a texel: an edge square to the side at a random offset keeps its boundary
/// texel when that texel is half covered, so it loses 0.25 texels on average (0.22 seen).
/// A mirrored, flipped or shifted view misses by many texels.
#[test]
fn impostor_coverage_matches_the_projected_vertices_in_every_cell() {
    let m = model();
    let o = opts(4, &[0.0, 40.0], 2, 32, &["walk", "wave"]);
    let a = bake_it(m, &o);
    let l = &a.layout;
    let cell = l.cell as f32;
    let (mut worst, mut sum, mut sides, mut over1) = (0.0f32, 0.0f32, 0, 0);
    for (e, entry) in a.entries.iter().enumerate() {
        // The rest pose has one frame.
        for f in 0..if entry.clip.is_some() { l.phases } else { 1 } {
            let verts = oracle_vertices(m, entry.clip, entry.duration * f as f32 / l.phases as f32);
            for p in 0..l.pitches.len() {
                for j in 0..l.yaws {
                    let d = l.view_dir(j, p);
                    let (r, u) = view_basis(d);
                    let (mut lo, mut hi) = ([f32::INFINITY; 2], [f32::NEG_INFINITY; 2]);
                    for v in &verts {
                        let q = *v - a.centre;
                        let x = (q.dot(r) / a.radius + 1.0) * 0.5 * cell;
                        let y = (1.0 - q.dot(u) / a.radius) * 0.5 * cell;
                        assert!(q.length() <= a.radius, "a vertex outside the bounding sphere");
                        lo = [lo[0].min(x), lo[1].min(y)];
                        hi = [hi[0].max(x), hi[1].max(y)];
                    }
                    let got = covered_box(&cell_of(&a, &a.albedo, e as u32, f, p, j), l.cell)
                        .unwrap_or_else(|| panic!("{} frame {f} pitch {p} yaw {j}: nothing covered", entry.name));
                    let what =
                        format!("{} frame {f} pitch {p} yaw {j}: box {got:?}, vertices {lo:?} {hi:?}", entry.name);
                    // Inward distance of each side (positive: the covered box is inside).
                    let inward = [got[0] - lo[0], got[1] - lo[1], hi[0] - got[2], hi[1] - got[3]];
                    for s in 0..4 {
                        let outer = if s < 2 {
                            [lo[0], lo[1]][s].floor() - got[s]
                        } else {
                            got[s] - [hi[0], hi[1]][s - 2].ceil()
                        };
                        assert!(outer <= 1e-3, "side {s} outside the vertices: {what}");
                        assert!(inward[s] <= 1.5, "side {s} {:.2} texels in: {what}", inward[s]);
                        worst = worst.max(inward[s]);
                        sum += inward[s].abs();
                        sides += 1;
                        over1 += (inward[s] > 1.0) as u32;
                    }
                }
            }
        }
    }
    let mean = sum / sides as f32;
    eprintln!("coverage box: {sides} sides, mean {mean:.2} texels, worst {worst:.2} inward, {over1} over 1");
    assert!(mean <= 0.5, "mean side {mean:.2} texels from the vertices");
}

/// Front (yaw 0) and back (yaw yaws/2) at pitch 0 project the same points along ±z onto
/// sample grids that are mirror images of each other (r = +x and r = −x, the sample
/// positions symmetric about the centre), so their coverage is exactly mirrored, whatever
/// the model's shape; only samples within rounding of a triangle edge can differ, and a
/// texel flips only when its count sits at the half-way threshold: at most 1 % of the
/// covered texels. The built-in is nearly symmetric, so that alone could not tell a
/// mirrored view: the wave clip raises the right hand (−x), which from the front must show
/// on the viewer's left (r = +x) and from the back on the right.
#[test]
fn impostor_back_view_mirrors_the_front_and_neither_is_mirrored() {
    let o = opts(4, &[0.0], 2, 32, &["wave"]);
    let a = bake_it(model(), &o);
    let c = a.layout.cell as usize;
    for e in 0..a.entries.len() as u32 {
        let front = cell_of(&a, &a.albedo, e, 0, 0, 0);
        let back = cell_of(&a, &a.albedo, e, 0, 0, 2);
        let covered = front.iter().filter(|t| t[3] >= 128).count();
        let differ = (0..c * c).filter(|&k| front[k][3] != back[(k / c) * c + (c - 1 - k % c)][3]).count();
        eprintln!("entry {e}: {differ} of {covered} covered texels differ from the mirrored back view");
        assert!(covered > 50 && differ * 100 <= covered, "entry {e}: {differ} of {covered}");
    }
    // The highest covered row's texels: left half from the front, right half from the back.
    let top_x = |t: &[[u8; 4]]| {
        let k = t.iter().position(|t| t[3] >= 128).unwrap();
        let row = k / c;
        let xs: Vec<usize> = (0..c).filter(|&x| t[row * c + x][3] >= 128).collect();
        xs.iter().sum::<usize>() as f32 / xs.len() as f32
    };
    let wave = a.entries.iter().position(|e| e.name == "wave").unwrap() as u32;
    let front = top_x(&cell_of(&a, &a.albedo, wave, 0, 0, 0));
    let back = top_x(&cell_of(&a, &a.albedo, wave, 0, 0, 2));
    assert!(front < c as f32 * 0.4 && back > c as f32 * 0.6, "raised hand at x {front} (front), {back} (back)");
}

#[test]
fn impostor_texels_follow_the_formats() {
    let a = bake_it(model(), &opts(4, &[0.0], 1, 32, &["idle"]));
    let rest = a.entries.len() as u32 - 1;
    let mut codes = [0usize; 256];
    let mut partial = 0;
    for k in 0..a.albedo.len() / 4 {
        let (al, n) = (a.albedo[k * 4 + 3], a.normal[k * 4 + 3]);
        // Coverage is the covered fraction of 16 samples: a multiple of 255/16, rounded.
        assert!((0..=16).any(|c| al == (c as f32 * 255.0 / 16.0).round() as u8), "coverage {al}");
        assert!(al > 0 || n == 0, "an empty texel with region {n}");
        partial += (al > 0 && al < 255) as usize;
        codes[n as usize] += 1;
    }
    for (c, &n) in codes.iter().enumerate() {
        assert!(n == 0 || [0, 64, 128, 191, 255].contains(&c), "region code {c}");
    }
    // Silhouette edges are partly covered texels.
    assert!(partial > 100, "{partial} partly covered texels");
    // Skin, shirt, trousers and hair all show from the front.
    let front_albedo = cell_of(&a, &a.albedo, rest, 0, 0, 0);
    let front = cell_of(&a, &a.normal, rest, 0, 0, 0);
    for code in [64, 128, 191, 255] {
        assert!(front.iter().any(|t| t[3] == code), "region {code} missing from the front view");
    }
    // Front-facing normals and nearer-than-centre depths dominate a front view.
    let inside: Vec<&[u8; 4]> =
        front.iter().zip(&front_albedo).filter(|(_, al)| al[3] >= 128).map(|(n, _)| n).collect();
    let facing = inside
        .iter()
        .filter(|t| crate::anim::impostor::oct8_decode(glam::Vec2::new(t[0] as f32, t[1] as f32) / 255.0).z > 0.3)
        .count();
    assert!(facing * 10 > inside.len() * 8, "{facing} of {} texels face +z", inside.len());
    // Dilation: every outside texel carries a colour, none is left black.
    assert!(front_albedo.iter().all(|t| t[0] as u32 + t[1] as u32 + t[2] as u32 > 0), "an undilated texel");
}

/// A 4x4 normal map of tilted normals (rgb = n · 0.5 + 0.5), bound to the material.
fn with_normal_map(m: &Model, scale: f32) -> Model {
    let mut m = m.clone();
    let mut rgba = Vec::new();
    for k in 0..16 {
        let n =
            Vec3::new(if k % 2 == 0 { 0.6 } else { -0.6 }, if k / 4 % 2 == 0 { 0.3 } else { -0.3 }, 0.74).normalize();
        let c = (n * 0.5 + 0.5) * 255.0;
        rgba.extend_from_slice(&[c.x.round() as u8, c.y.round() as u8, c.z.round() as u8, 255]);
    }
    m.textures.push(Texture { name: "tilted".into(), width: 4, height: 4, rgba });
    m.materials[0].normal_texture = Some(m.textures.len() - 1);
    m.materials[0].normal_scale = scale;
    m
}

/// The normal map is applied: at scale 0 it is the flat map (the interpolated normal, to
/// within one 8-bit step of the octahedral code, as renormalising may round), at scale 1
/// the tilted map moves most covered texels' normals by several steps.
#[test]
fn impostor_normal_map_is_applied_by_its_scale() {
    let o = opts(2, &[0.0], 1, 16, &["idle"]);
    let plain = bake_it(model(), &o);
    let zero = bake_it(&with_normal_map(model(), 0.0), &o);
    let full = bake_it(&with_normal_map(model(), 1.0), &o);
    assert_eq!(plain.albedo, full.albedo, "the normal map changes no colour");
    let step = |a: &ImpostorAtlas, k: usize| {
        (plain.normal[k] as i32 - a.normal[k] as i32)
            .abs()
            .max((plain.normal[k + 1] as i32 - a.normal[k + 1] as i32).abs())
    };
    let inside: Vec<usize> =
        (0..plain.albedo.len() / 4).filter(|&k| plain.albedo[k * 4 + 3] == 255).map(|k| k * 4).collect();
    assert!(inside.iter().all(|&k| step(&zero, k) <= 1), "scale 0 is not the flat map");
    let moved = inside.iter().filter(|&&k| step(&full, k) >= 4).count();
    assert!(moved * 2 > inside.len(), "only {moved} of {} texels moved", inside.len());
}

#[test]
fn impostor_leaves_props_out() {
    let mut m = model().clone();
    m.attach(&asset::props::load_prop("builtin:rifle").unwrap(), "hand.R").unwrap();
    assert!(m.materials.iter().any(|x| x.prop.is_some()));
    let o = opts(2, &[0.0], 2, 16, &["walk"]);
    assert_eq!(bake_it(&m, &o), bake_it(model(), &o));
}

#[test]
fn impostor_layout_and_budget_errors_name_the_knob() {
    let m = model();
    let cases: Vec<(ImpostorOptions, &str)> = vec![
        (opts(0, &[0.0], 1, 16, &[]), "--yaws"),
        (opts(4, &[0.0], 0, 16, &[]), "--phases"),
        (opts(4, &[0.0], 1, 3, &[]), "--cell"),
        (opts(4, &[], 1, 16, &[]), "--pitches"),
        (opts(4, &[20.0, 10.0], 1, 16, &[]), "ascending"),
        (opts(4, &[0.0, 90.0], 1, 16, &[]), "-89 to 89"),
        (opts(4, &[f32::NAN], 1, 16, &[]), "-89 to 89"),
        (opts(1024, &[0.0], 1, 32, &[]), "lower --yaws or --cell"),
        (opts(4, &[0.0], 1000, 16, &[]), "lower --phases"),
        (opts(4, &[0.0], 1, 16, &["nope"]), "no clip 'nope'"),
        (ImpostorOptions { budget_mib: f32::NAN, ..opts(4, &[0.0], 1, 16, &[]) }, "--budget-mib"),
        (ImpostorOptions { budget_mib: 1.0, ..ImpostorOptions::default() }, "raise --budget-mib"),
    ];
    for (o, want) in cases {
        let e = bake(m, &o, &mut |_, _| panic!("{want}: baked")).unwrap_err().to_string();
        assert!(e.contains(want) && !e.contains('\n'), "{want}: {e}");
    }
    // The budget error names the model and the bytes (default layout: 576 x 7056 x 8: 12
    // yaws of 48 texels; three clips of 16 frames and one rest frame, 3 pitches of 48).
    let e = bake(m, &ImpostorOptions { budget_mib: 1.0, ..ImpostorOptions::default() }, &mut |_, _| {})
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("builtin:humanoid") && e.contains(&(576 * 7056 * 8).to_string()), "{e}");
}

#[test]
fn impostor_cache_writes_then_reads_the_same_atlas() {
    let dir = std::env::temp_dir().join(format!("horde-impostor-cache-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let o = opts(2, &[0.0], 1, 8, &["idle"]);
    let first = cached_in(&dir, model(), &o).unwrap();
    let key = fingerprint(model(), &o).unwrap();
    let file = dir.join(format!("impostor-{key:016x}.hia"));
    assert!(file.is_file());
    let second = cached_in(&dir, model(), &o).unwrap();
    assert_eq!(first, second);
    assert_eq!(std::fs::read(&file).unwrap(), to_bytes(&first, key));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn impostor_cell_view_is_the_contracts_square() {
    let v = CellView::new(Vec3::Z, Vec3::new(0.0, 1.0, 0.0), 2.0, 16);
    // The square's corners and centre in texel units (y down).
    assert!((v.project(Vec3::new(-2.0, 3.0, 0.0)) - Vec3::new(0.0, 0.0, 0.0)).length() < 1e-5);
    assert!((v.project(Vec3::new(2.0, -1.0, 0.5)) - Vec3::new(16.0, 16.0, 0.5)).length() < 1e-5);
    assert!((v.project(Vec3::new(0.0, 1.0, -1.0)) - Vec3::new(8.0, 8.0, -1.0)).length() < 1e-5);
}
