//! The classic skinning test piece: a capped cylinder up +Y on two joints, weighted from the
//! lower to the upper joint across its middle, with a clip that twists the upper joint about
//! the axis from 0 to 180 degrees. Under linear blend skinning the middle collapses (the
//! "candy wrapper"); dual quaternions keep its cross-section. `horde compare skinning` and
//! the DQS tests use it.

use super::builtin_high::smoothstep;
use super::{
    Channel, ChannelPath, Clip, Interpolation, Material, Model, PaletteEntry, Primitive, SkelNode, Skeleton, Skin,
    Transform,
};
use glam::{Mat4, Quat, Vec2, Vec3, Vec4};

/// Length and radius (m), rings along the length, segments around.
pub const LENGTH: f32 = 1.6;
pub const RADIUS: f32 = 0.18;
pub const RINGS: usize = 41;
pub const SEGMENTS: usize = 32;
/// The weights pass from the lower to the upper joint between these fractions of the length.
pub const BLEND: [f32; 2] = [0.3, 0.7];
/// Seconds the twist clip takes from 0 to 180 degrees.
pub const TWIST_SECONDS: f32 = 1.0;

/// Vertex index of ring `r`, segment `s` (the side vertices come first, ring by ring).
pub fn ring_vertex(r: usize, s: usize) -> usize {
    r * SEGMENTS + s % SEGMENTS
}

/// The ring at the middle of the length (where the weights are half and half).
pub const MIDDLE_RING: usize = RINGS / 2;

/// The time of the twist clip at which the upper joint has turned `deg` degrees.
pub fn time_for_twist(deg: f32) -> f32 {
    TWIST_SECONDS * (deg / 180.0).clamp(0.0, 1.0)
}

/// The twist cylinder: joints `lower` (root) and `upper` (at the middle), clip `twist`.
pub fn twist_cylinder() -> Model {
    let nodes = vec![
        SkelNode { name: "lower".into(), source_node: 0, parent: None, rest: Transform::IDENTITY },
        SkelNode {
            name: "upper".into(),
            source_node: 1,
            parent: Some(0),
            rest: Transform { translation: Vec3::Y * (LENGTH * 0.5), ..Transform::IDENTITY },
        },
    ];
    let skin = Skin {
        name: "cylinder".into(),
        joints: vec![0, 1],
        inverse_bind: vec![Mat4::IDENTITY, Mat4::from_translation(-Vec3::Y * (LENGTH * 0.5))],
    };
    let skeleton = Skeleton {
        nodes,
        skins: vec![skin],
        palette: vec![PaletteEntry::Joint { skin: 0, joint: 0 }, PaletteEntry::Joint { skin: 0, joint: 1 }],
    };
    let mut p = Primitive { skinned: true, source_node: 2, ..Default::default() };
    let push = |p: &mut Primitive, pos: Vec3, n: Vec3, t: Vec4, uv: Vec2| {
        let w = smoothstep(BLEND[0] * LENGTH, BLEND[1] * LENGTH, pos.y);
        let (j, wt) = super::pack_influences(&[(0, 1.0 - w), (1, w)], 0);
        p.positions.push(pos);
        p.normals.push(n);
        p.tangents.push(t);
        p.uvs.push(uv);
        p.joints.push(j);
        p.weights.push(wt);
    };
    for r in 0..RINGS {
        let y = LENGTH * r as f32 / (RINGS - 1) as f32;
        for s in 0..SEGMENTS {
            let a = std::f32::consts::TAU * s as f32 / SEGMENTS as f32;
            let n = Vec3::new(a.cos(), 0.0, a.sin());
            let t = Vec4::new(-a.sin(), 0.0, a.cos(), 1.0);
            push(&mut p, n * RADIUS + Vec3::Y * y, n, t, Vec2::new(s as f32 / SEGMENTS as f32, y / LENGTH));
        }
    }
    for r in 0..RINGS - 1 {
        for s in 0..SEGMENTS {
            let (a, b, c, d) =
                (ring_vertex(r, s), ring_vertex(r, s + 1), ring_vertex(r + 1, s), ring_vertex(r + 1, s + 1));
            // Outward, counter-clockwise seen from outside.
            p.indices.extend_from_slice(&[a as u32, c as u32, b as u32, b as u32, c as u32, d as u32]);
        }
    }
    // Caps: a centre vertex and a fan at each end.
    for (y, n) in [(0.0f32, -Vec3::Y), (LENGTH, Vec3::Y)] {
        let base = p.positions.len() as u32;
        push(&mut p, Vec3::Y * y, n, Vec4::new(1.0, 0.0, 0.0, 1.0), Vec2::splat(0.5));
        for s in 0..SEGMENTS {
            let a = std::f32::consts::TAU * s as f32 / SEGMENTS as f32;
            let q = Vec3::new(a.cos() * RADIUS, y, a.sin() * RADIUS);
            push(&mut p, q, n, Vec4::new(1.0, 0.0, 0.0, 1.0), Vec2::new(0.5 + 0.5 * a.cos(), 0.5 + 0.5 * a.sin()));
        }
        for s in 0..SEGMENTS as u32 {
            let (i, j) = (base + 1 + s, base + 1 + (s + 1) % SEGMENTS as u32);
            if n.y > 0.0 {
                p.indices.extend_from_slice(&[base, j, i]);
            } else {
                p.indices.extend_from_slice(&[base, i, j]);
            }
        }
    }
    debug_assert!(p.weights.iter().all(|w| (w.iter().sum::<f32>() - 1.0).abs() < 1e-5));
    p.attributes = vec!["(built by code: the twist cylinder)".into()];
    let keys = 7;
    let times: Vec<f32> = (0..keys).map(|k| TWIST_SECONDS * k as f32 / (keys - 1) as f32).collect();
    let values =
        times.iter().map(|t| Vec4::from(Quat::from_rotation_y(std::f32::consts::PI * t / TWIST_SECONDS))).collect();
    let clip = Clip {
        name: Some("twist".into()),
        duration: TWIST_SECONDS,
        channels: vec![Channel {
            node: 1,
            path: ChannelPath::Rotation,
            interpolation: Interpolation::Linear,
            times,
            values,
        }],
        morph_weights: Vec::new(),
    };
    let material = Material {
        name: "cylinder".into(),
        base_color: Vec4::new(0.75, 0.72, 0.68, 1.0),
        base_color_texture: None,
        normal_texture: None,
        ..Material::default()
    };
    let model =
        Model::new("twist cylinder".into(), skeleton, vec![clip], vec![p], vec![material], Vec::new(), Vec::new());
    debug_assert!(model.validate().is_ok());
    model
}

/// Area of a closed cross-section: `points` (roughly one ring around `axis` through `centre`)
/// projected onto the plane perpendicular to `axis`, ordered by angle around the centre, and
/// the polygon's shoelace area. Right for star-shaped sections (a ring, a pinched ring).
pub fn cross_section_area(points: &[Vec3], centre: Vec3, axis: Vec3) -> f32 {
    let axis = axis.normalize();
    let (e1, e2) = axis.any_orthonormal_pair();
    let mut p: Vec<(f32, Vec2)> = points
        .iter()
        .map(|&q| {
            let d = q - centre;
            let v = Vec2::new(d.dot(e1), d.dot(e2));
            (v.y.atan2(v.x), v)
        })
        .collect();
    p.sort_by(|a, b| a.0.total_cmp(&b.0));
    let n = p.len();
    (0..n).map(|i| p[i].1.perp_dot(p[(i + 1) % n].1)).sum::<f32>().abs() * 0.5
}
