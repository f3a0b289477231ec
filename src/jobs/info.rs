//! `horde info ASSET`: joint tree, clips, meshes, materials and textures.

use crate::asset::{ChannelPath, Interpolation, Model, PaletteEntry};
use crate::error::Result;
use std::fmt::Write as _;

pub fn run(source: &str, load: &crate::asset::LoadOptions) -> Result<()> {
    let model = crate::runtime::load_asset_with(source, load)?;
    print!("{}", describe(&model));
    Ok(())
}

fn interp_name(i: Interpolation) -> &'static str {
    match i {
        Interpolation::Step => "STEP",
        Interpolation::Linear => "LINEAR",
        Interpolation::CubicSpline => "CUBICSPLINE",
    }
}

fn path_name(p: ChannelPath) -> &'static str {
    match p {
        ChannelPath::Translation => "translation",
        ChannelPath::Rotation => "rotation",
        ChannelPath::Scale => "scale",
    }
}

pub fn describe(m: &Model) -> String {
    let mut s = String::new();
    let skel = &m.skeleton;
    let _ = writeln!(s, "{}", m.source);
    for n in &m.notes {
        let _ = writeln!(s, "{n}");
    }
    let joint_of: std::collections::HashMap<u32, usize> = skel
        .palette
        .iter()
        .enumerate()
        .filter(|&(_i, e)| matches!(e, PaletteEntry::Joint { .. }))
        .map(|(i, e)| (skel.palette_node(*e), i))
        .collect();
    let _ =
        writeln!(s, "nodes: {} ({} skins, {} palette entries)", skel.nodes.len(), skel.skins.len(), skel.palette.len());
    for (i, n) in skel.nodes.iter().enumerate() {
        let depth = std::iter::successors(n.parent, |&p| skel.nodes[p as usize].parent).count();
        let tag = match joint_of.get(&(i as u32)) {
            Some(j) => format!(" [joint, palette {j}]"),
            None => String::new(),
        };
        let _ = writeln!(s, "  {}{} (node {}){tag}", "  ".repeat(depth), n.name, n.source_node);
    }
    let _ = writeln!(s, "clips: {}", m.clips.len());
    for (i, c) in m.clips.iter().enumerate() {
        let mut kinds: Vec<String> =
            c.channels.iter().map(|ch| format!("{} {}", path_name(ch.path), interp_name(ch.interpolation))).collect();
        kinds.extend(c.morph_weights.iter().map(|ch| format!("weights {}", interp_name(ch.interpolation))));
        kinds.sort();
        kinds.dedup();
        let name = c.name.clone().unwrap_or_else(|| "(unnamed)".into());
        let _ = writeln!(
            s,
            "  {i}: {name}  duration {:.3} s, {} channels: {}",
            c.duration,
            c.channels.len() + c.morph_weights.len(),
            kinds.join(", ")
        );
    }
    // Locomotion of each clip, measured from the motion: the rig's feet for a humanoid, else
    // leaf joints near the ground (retarget::locomotion).
    let map = crate::asset::rig::map(m);
    if let Ok(feet) = crate::retarget::locomotion::feet_of(m, Some(&map), &[]) {
        let names: Vec<&str> = feet.joints().iter().map(|&j| m.skeleton.nodes[j as usize].name.as_str()).collect();
        let how = if feet.how == "rig" { "the rig's" } else { "leaf joints near the ground" };
        let _ = writeln!(
            s,
            "locomotion (measured; feet: {how}: {}; speed: where the planted feet do not slide, slip: how fast they slide at it as animated, p95):",
            names.join(", ")
        );
        let label_of = |k: usize| match (feet.how, k) {
            ("rig", 0) => "L".to_string(),
            ("rig", 1) => "R".to_string(),
            _ => names[k].to_string(),
        };
        for ci in 0..m.clips.len() {
            let label = m.clips[ci].label(ci);
            match crate::retarget::locomotion::analyse(m, ci, &feet) {
                Some(a) => {
                    let phases = |v: &[(f32, f32)]| {
                        if v.is_empty() {
                            "none".to_string()
                        } else {
                            v.iter().map(|(a, b)| format!("{a:.2}-{b:.2}")).collect::<Vec<_>>().join(" ")
                        }
                    };
                    let contacts: Vec<String> =
                        a.contacts.iter().enumerate().map(|(k, c)| format!("{} {}", label_of(k), phases(c))).collect();
                    let _ = writeln!(
                        s,
                        "  {ci}: {label}  {:.2} units/s ({}), slip {:.2} units/s, contacts {}",
                        a.speed,
                        if a.root_motion { "root motion" } else { "in place" },
                        a.slip_p95,
                        contacts.join(", ")
                    );
                }
                None => {
                    let _ = writeln!(s, "  {ci}: {label}  no foot contacts");
                }
            }
        }
    }
    if !m.masks.is_empty() {
        let names: Vec<String> = m
            .masks
            .iter()
            .map(|k| format!("{} ({} nodes)", k.name, k.weights.iter().filter(|w| **w > 0.0).count()))
            .collect();
        let _ = writeln!(s, "masks: {}", names.join(", "));
    }
    if !m.additive.is_empty() {
        let names: Vec<&str> = m.additive.iter().map(|a| a.name.as_str()).collect();
        let _ = writeln!(s, "additive reference poses: {}", names.join(", "));
    }
    if !m.sockets.is_empty() {
        let names: Vec<String> =
            m.sockets.iter().map(|k| format!("{} (on {})", k.name, m.skeleton.nodes[k.node as usize].name)).collect();
        let _ = writeln!(s, "sockets: {} (and every node name)", names.join(", "));
    }
    let _ = writeln!(
        s,
        "meshes: {} primitives, {} vertices, {} triangles",
        m.primitives.len(),
        m.vertex_count(),
        m.triangle_count()
    );
    for p in &m.primitives {
        let _ = writeln!(
            s,
            "  node {} mesh {} primitive {}: {} vertices, {} triangles, material {}, {}; {}",
            p.source_node,
            p.source_mesh,
            p.source_primitive,
            p.positions.len(),
            p.indices.len() / 3,
            p.material,
            if p.skinned { influences(p) } else { "rigid".into() },
            p.attributes.join(", ")
        );
        if !p.morphs.is_empty() {
            let targets: Vec<String> = p
                .morphs
                .iter()
                .enumerate()
                .map(|(k, t)| {
                    let name = if t.name.is_empty() { format!("#{k}") } else { t.name.clone() };
                    format!("{name} ({} vertices)", t.vertices.len())
                })
                .collect();
            let w: Vec<String> = p.morph_weights.iter().map(|w| format!("{w}")).collect();
            let _ = writeln!(
                s,
                "    morph targets: {} (default weights [{}]): {}",
                p.morphs.len(),
                w.join(", "),
                targets.join(", ")
            );
        }
    }
    let ratios = crate::asset::lod::DEFAULT_LOD_RATIOS;
    let _ = m.primitives.is_empty()
        || writeln!(
            s,
            "LODs (meshoptimizer, targets {:?} of the triangles; error relative to the mesh extent):",
            ratios
        )
        .is_ok();
    for (pi, p) in m.primitives.iter().enumerate() {
        let lods = crate::asset::lod::generate_lods(p, &ratios);
        let mut line = format!("  primitive {pi}: LOD0 {} triangles", p.indices.len() / 3);
        for (l, lod) in lods.iter().enumerate() {
            match m.lods.get(l).map(|lv| &lv[pi]) {
                Some(a) => {
                    let e = crate::passes::character::authored_error(p, a);
                    let (t, v) = (a.indices.len() / 3, a.positions.len());
                    let _ = write!(line, ", LOD{} {t} (MSFT_lod, {v} vertices, error {e:.4})", l + 1);
                }
                None => {
                    let (t, v, e) = (lod.triangle_count, lod.vertices.len(), lod.error);
                    let _ = write!(line, ", LOD{} {t} ({v} vertices, error {e:.4})", l + 1);
                }
            }
        }
        let _ = writeln!(s, "{line}");
    }
    let _ = writeln!(s, "materials: {}", m.materials.len());
    for (i, mat) in m.materials.iter().enumerate() {
        let tex = |t: Option<usize>| t.map(|i| format!("texture {i}")).unwrap_or_else(|| "none".into());
        let _ = writeln!(
            s,
            "  {i}: {}  base colour {:?} ({}), normal map {} (scale {})",
            mat.name,
            mat.base_color.to_array(),
            tex(mat.base_color_texture),
            tex(mat.normal_texture),
            mat.normal_scale
        );
    }
    let _ = writeln!(s, "textures: {}", m.textures.len());
    for (i, t) in m.textures.iter().enumerate() {
        let _ = writeln!(s, "  {i}: {} {}x{}", t.name, t.width, t.height);
    }
    s
}

/// "skinned, up to N influences (M vertices with more than 4)".
fn influences(p: &crate::asset::Primitive) -> String {
    let wide = p.weights.iter().filter(|w| w[4..].iter().any(|&x| x != 0.0)).count();
    let n = p.influences();
    let mut s = format!("skinned, up to {n} influence{}", if n == 1 { "" } else { "s" });
    if wide > 0 {
        s += &format!(" ({wide} vertices with more than 4)");
    }
    s
}
