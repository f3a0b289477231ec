//! Humanoid rig mapping: which node of a skeleton is the hips, the left thigh, the right hand,
//! found from names across the common conventions, ordered along the skeleton's chains, and
//! checked against the rest pose.
//!
//! **Canonical bones** ([`BONES`]): hips, spine, chest, upper_chest, neck, head, and per side
//! (`.L`, `.R`) shoulder, upper_arm, forearm, hand, thigh, shin, foot, toes. [`REQUIRED`] are
//! the ones retargeting and foot IK cannot do without (hips, spine, head, upper arms,
//! forearms, thighs, shins, feet); the rest are mapped when present.
//!
//! **Names.** A node's name is cut into lower-case words (separators, camel case, letters and
//! digits, namespace prefixes such as `mixamorig:` dropped), its side read from `L`/`R`/
//! `left`/`right` words or a fused `l`/`r` (`lhand`, `LHipJoint`), and the rest joined into
//! a key: `upleg`, `thigh`, `calf`, `lowerarm`, `toebase`... ([`role_of`]). Mixamo
//! (`LeftUpLeg`), Blender (`thigh.L`, `upper_arm_l`), CMU (`LeftHip`, `LHipJoint`, `lhand`),
//! Unreal (`thigh_l`, `calf_l`, `clavicle_l`), the built-in's and generic numbered chains
//! (`leg_joint_L_1`, `arm_joint_L__4_`, CesiumMan's) all give keys.
//!
//! **Chains.** Names alone are ambiguous (`shoulder` is a clavicle in Mixamo and an upper arm
//! in CMU, `leg` is a shin in Mixamo and any leg joint in CesiumMan), so each limb is found
//! from an anchor outwards: the foot (first `foot`/`ankle` of that side), then its nearest leg
//! ancestor is the shin and the shin's the thigh, its leg child the toes; the hand (first
//! `hand`/`wrist`), then forearm, upper arm and shoulder up the arm's ancestors. A limb with
//! no named anchor (numbered chains) is assigned in chain order. A bone found by its own name
//! where the chain breaks (Gobot's feet are separate bones) is taken by name. The hips are
//! the thighs' nearest common ancestor, the head the first `head` (else the top of the neck
//! chain), the neck the head's nearest `neck` ancestor, and the spine bones the nodes
//! between hips and head, bottom up: spine, chest, upper_chest (the top one, with three or
//! more).
//!
//! **Checks** (the rest pose, model space, +Y up): legs go down from the hips and the head is
//! above them with the spine within 45 degrees of vertical (the Fox's runs horizontally: not
//! a humanoid); each limb is a parent-to-child chain; the left thigh is on the character's
//! left, with forward taken from the feet to the toes (else +Z, glTF's front). A failed
//! check lowers the confidence; a missing required bone or a horizontal spine makes the
//! model "not a humanoid".
//!
//! **Override**: a TOML file, `[bones]` with `canonical = "node name"` (or `""` to unmap),
//! applied over the automatic mapping ([`load_overrides`]).

use super::{AssetError, Model, Result};
use glam::{Mat4, Vec3};
use serde::Serialize;
use std::path::Path;

/// The canonical bones, in a fixed order (indices are [`Bone`]).
pub const BONES: [&str; 22] = [
    "hips",
    "spine",
    "chest",
    "upper_chest",
    "neck",
    "head",
    "shoulder.L",
    "upper_arm.L",
    "forearm.L",
    "hand.L",
    "thigh.L",
    "shin.L",
    "foot.L",
    "toes.L",
    "shoulder.R",
    "upper_arm.R",
    "forearm.R",
    "hand.R",
    "thigh.R",
    "shin.R",
    "foot.R",
    "toes.R",
];

/// An index into [`BONES`].
pub type Bone = usize;
pub const HIPS: Bone = 0;
pub const SPINE: Bone = 1;
pub const CHEST: Bone = 2;
pub const UPPER_CHEST: Bone = 3;
pub const NECK: Bone = 4;
pub const HEAD: Bone = 5;
/// Per-side bones: `side_base(s) + SHOULDER` and so on (s = 0 left, 1 right).
pub const SHOULDER: Bone = 0;
pub const UPPER_ARM: Bone = 1;
pub const FOREARM: Bone = 2;
pub const HAND: Bone = 3;
pub const THIGH: Bone = 4;
pub const SHIN: Bone = 5;
pub const FOOT: Bone = 6;
pub const TOES: Bone = 7;

/// The first per-side bone of side `s` (0 left, 1 right).
pub const fn side_base(s: usize) -> Bone {
    6 + 8 * s
}

/// Bones a mapping must have for the model to count as a humanoid.
pub const REQUIRED: [Bone; 13] = [
    HIPS,
    SPINE,
    HEAD,
    side_base(0) + UPPER_ARM,
    side_base(0) + FOREARM,
    side_base(0) + THIGH,
    side_base(0) + SHIN,
    side_base(0) + FOOT,
    side_base(1) + UPPER_ARM,
    side_base(1) + FOREARM,
    side_base(1) + THIGH,
    side_base(1) + SHIN,
    side_base(1) + FOOT,
];

/// How a bone was found.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum How {
    /// Its own name says what it is.
    Name,
    /// Its place in a chain (anchored at a named foot or hand, or a numbered chain).
    Chain,
    /// The override file.
    File,
}

/// One check on the rest pose.
#[derive(Clone, Debug, Serialize)]
pub struct Check {
    pub name: &'static str,
    pub ok: bool,
    pub detail: String,
}

/// A skeleton's humanoid mapping.
#[derive(Clone, Debug, Serialize)]
pub struct RigMap {
    /// Skeleton node of each canonical bone ([`BONES`] order).
    #[serde(skip)]
    pub nodes: [Option<u32>; 22],
    #[serde(skip)]
    pub how: [Option<How>; 22],
    pub checks: Vec<Check>,
    /// In [0, 1]: bones found by name count 1, by chain 0.8, by file 1, over the bones mapped,
    /// times the fraction of checks passed.
    pub confidence: f32,
    /// The character's forward and up in model space (unit vectors).
    pub forward: [f32; 3],
    pub up: [f32; 3],
    /// Rest-pose hip height above the lower foot (model units), and mean leg length (thigh to
    /// shin to foot).
    pub hip_height: f32,
    pub leg_length: f32,
}

impl RigMap {
    pub fn get(&self, b: Bone) -> Option<u32> {
        self.nodes[b]
    }
    /// Required bones with no node.
    pub fn missing_required(&self) -> Vec<&'static str> {
        REQUIRED.iter().filter(|&&b| self.nodes[b].is_none()).map(|&b| BONES[b]).collect()
    }
    pub fn missing_optional(&self) -> Vec<&'static str> {
        (0..BONES.len()).filter(|b| !REQUIRED.contains(b) && self.nodes[*b].is_none()).map(|b| BONES[b]).collect()
    }
    /// A humanoid: every required bone, and the spine check passed.
    pub fn is_humanoid(&self) -> bool {
        self.missing_required().is_empty() && self.checks.iter().all(|c| c.ok || c.name != "upright")
    }
    /// Why it is not a humanoid (None when it is).
    pub fn not_humanoid_reason(&self) -> Option<String> {
        let missing = self.missing_required();
        if !missing.is_empty() {
            return Some(format!("not a humanoid: missing {}", missing.join(", ")));
        }
        self.checks.iter().find(|c| c.name == "upright" && !c.ok).map(|c| format!("not a humanoid: {}", c.detail))
    }
    /// The mapping's required part or a one-line error naming the model.
    pub fn require_humanoid(self, model: &Model) -> Result<RigMap> {
        match self.not_humanoid_reason() {
            None => Ok(self),
            Some(r) => Err(AssetError::invalid(Path::new(&model.source), r)),
        }
    }
}

/// Find the humanoid mapping of a model's skeleton (see the module docs).
pub fn map(model: &Model) -> RigMap {
    let skel = &model.skeleton;
    let n = skel.nodes.len();
    let local: Vec<super::Transform> = skel.nodes.iter().map(|x| x.rest).collect();
    let mut rest = vec![Mat4::IDENTITY; n];
    crate::anim::local_to_model(skel, &local, &mut rest);
    // Only skin joints take part when there is a skin (mesh and helper nodes do not).
    let joint = skel.joint_mask();
    let named: Vec<Named> = skel.nodes.iter().map(|x| role_of(&x.name)).collect();
    let parent = |i: u32| skel.nodes[i as usize].parent;
    let ancestors = |i: u32| std::iter::successors(parent(i), move |&p| parent(p));
    let is_ancestor = |a: u32, d: u32| ancestors(d).any(|x| x == a);
    let depth = |i: u32| ancestors(i).count();
    let mut nodes = [None; 22];
    let mut how = [None; 22];
    let of = |s: usize, class: Class| -> Vec<u32> {
        let mut v: Vec<u32> = (0..n as u32)
            .filter(|&i| joint[i as usize] && named[i as usize].side == Some(s) && named[i as usize].class == class)
            .collect();
        v.sort_by_key(|&i| (depth(i), i));
        v
    };
    let named_as = |list: &[u32], role: Bone| list.iter().copied().find(|&i| named[i as usize].role == Some(role));
    // The nearest ancestor of `i` in `list`.
    let up_in = |list: &[u32], i: u32| ancestors(i).find(|a| list.contains(a));
    let child_in = |list: &[u32], i: u32| list.iter().copied().find(|&c| parent(c) == Some(i));
    for s in 0..2 {
        let base = side_base(s);
        let set = |b: Bone, v: Option<u32>, h: How, nodes: &mut [Option<u32>; 22], how: &mut [Option<How>; 22]| {
            if nodes[base + b].is_none() {
                if let Some(v) = v {
                    nodes[base + b] = Some(v);
                    how[base + b] = Some(h);
                }
            }
        };
        let h = |i: u32, role: Bone| if named[i as usize].role == Some(role) { How::Name } else { How::Chain };
        // Legs, anchored at the foot.
        let legs = of(s, Class::Leg);
        let foot = named_as(&legs, FOOT);
        if let Some(f) = foot {
            set(FOOT, Some(f), How::Name, &mut nodes, &mut how);
            let shin = up_in(&legs, f).or_else(|| named_as(&legs, SHIN));
            if let Some(sh) = shin {
                set(SHIN, Some(sh), h(sh, SHIN), &mut nodes, &mut how);
                let thigh = up_in(&legs, sh).filter(|&t| named[t as usize].role != Some(FOOT));
                let thigh = thigh.or_else(|| named_as(&legs, THIGH));
                if let Some(t) = thigh {
                    set(THIGH, Some(t), h(t, THIGH), &mut nodes, &mut how);
                }
            }
            let toes = child_in(&legs, f).or_else(|| named_as(&legs, TOES).filter(|&t| is_ancestor(f, t)));
            if let Some(t) = toes {
                set(TOES, Some(t), h(t, TOES), &mut nodes, &mut how);
            }
        } else if let Some(chain) = longest_chain(&legs, &parent) {
            // Numbered: thigh, shin, foot, toes in order.
            for (k, &i) in chain.iter().take(4).enumerate() {
                set(THIGH + k, Some(i), How::Chain, &mut nodes, &mut how);
            }
        }
        // Arms, anchored at the hand (or, without one, the forearm).
        let arms = of(s, Class::Arm);
        let hand = named_as(&arms, HAND);
        let forearm = match hand {
            Some(hd) => {
                set(HAND, Some(hd), How::Name, &mut nodes, &mut how);
                up_in(&arms, hd)
            }
            None => named_as(&arms, FOREARM),
        };
        if let Some(fa) = forearm {
            set(FOREARM, Some(fa), h(fa, FOREARM), &mut nodes, &mut how);
            if hand.is_none() {
                set(HAND, child_in(&arms, fa), How::Chain, &mut nodes, &mut how);
            }
            let upper = up_in(&arms, fa).or_else(|| named_as(&arms, UPPER_ARM));
            if let Some(u) = upper {
                set(UPPER_ARM, Some(u), h(u, UPPER_ARM), &mut nodes, &mut how);
                set(SHOULDER, up_in(&arms, u), How::Chain, &mut nodes, &mut how);
            }
        } else if let Some(chain) = longest_chain(&arms, &parent) {
            // Numbered: the last three are upper arm, forearm, hand; a fourth above is the shoulder.
            let k = chain.len();
            if k >= 3 {
                for (j, &i) in chain[k - 3..].iter().enumerate() {
                    set(UPPER_ARM + j, Some(i), How::Chain, &mut nodes, &mut how);
                }
                if k >= 4 {
                    set(SHOULDER, Some(chain[k - 4]), How::Chain, &mut nodes, &mut how);
                }
            } else if k == 2 {
                set(UPPER_ARM, Some(chain[0]), How::Chain, &mut nodes, &mut how);
                set(FOREARM, Some(chain[1]), How::Chain, &mut nodes, &mut how);
            }
        }
        // A named shoulder bone above the upper arm (CMU's collar is found by the chain).
        if nodes[base + SHOULDER].is_none() {
            if let Some(u) = nodes[base + UPPER_ARM] {
                let cand =
                    arms.iter().copied().find(|&c| named[c as usize].role == Some(SHOULDER) && is_ancestor(c, u));
                if let Some(c) = cand {
                    nodes[base + SHOULDER] = Some(c);
                    how[base + SHOULDER] = Some(How::Name);
                }
            }
        }
    }
    // Centre: hips = the thighs' nearest common ancestor (else a node named hips).
    let lca = |a: u32, b: u32| ancestors(a).find(|&x| x == b || is_ancestor(x, b));
    let named_centre = |class: Class| {
        (0..n as u32)
            .filter(|&i| joint[i as usize] && named[i as usize].class == class && named[i as usize].side.is_none())
            .min_by_key(|&i| (depth(i), i))
    };
    match (nodes[side_base(0) + THIGH], nodes[side_base(1) + THIGH]) {
        (Some(a), Some(b)) => {
            if let Some(x) = lca(a, b) {
                nodes[HIPS] = Some(x);
                how[HIPS] = Some(if named[x as usize].class == Class::Hips { How::Name } else { How::Chain });
            }
        }
        _ => {
            if let Some(x) = named_centre(Class::Hips) {
                nodes[HIPS] = Some(x);
                how[HIPS] = Some(How::Name);
            }
        }
    }
    // Head: the first named head, else the top of the neck chain.
    let necks: Vec<u32> = {
        let mut v: Vec<u32> =
            (0..n as u32).filter(|&i| joint[i as usize] && named[i as usize].class == Class::Neck).collect();
        v.sort_by_key(|&i| (depth(i), i));
        v
    };
    if let Some(hd) = named_centre(Class::Head) {
        nodes[HEAD] = Some(hd);
        how[HEAD] = Some(How::Name);
    } else if let Some(&top) = necks.iter().max_by_key(|&&i| (depth(i), i)) {
        if necks.len() >= 2 {
            nodes[HEAD] = Some(top);
            how[HEAD] = Some(How::Chain);
        }
    }
    if let Some(hd) = nodes[HEAD] {
        if let Some(nk) = ancestors(hd).find(|a| necks.contains(a)) {
            nodes[NECK] = Some(nk);
            how[NECK] = Some(How::Name);
        }
        // Spine bones: the nodes on the tree path from the hips to the head (or neck),
        // bottom up, neck-named ones left out.
        if let Some(hips) = nodes[HIPS] {
            let top = nodes[NECK].unwrap_or(hd);
            let path = tree_path(hips, top, &parent);
            let chain: Vec<u32> = path
                .into_iter()
                .filter(|&i| joint[i as usize] && i != hips && i != top && !necks.contains(&i))
                .collect();
            let assign: &[(usize, Bone)] = match chain.len() {
                0 => &[],
                1 => &[(0, SPINE)],
                2 => &[(0, SPINE), (1, CHEST)],
                _ => &[(0, SPINE), (1, CHEST), (usize::MAX, UPPER_CHEST)],
            };
            for &(k, b) in assign {
                let i = if k == usize::MAX { chain[chain.len() - 1] } else { chain[k] };
                nodes[b] = Some(i);
                how[b] = Some(if named[i as usize].class == Class::Spine { How::Name } else { How::Chain });
            }
        }
    }
    finish(nodes, how, &rest, skel)
}

/// The longest parent-to-child run within `list` (sorted by depth), at least two long.
fn longest_chain(list: &[u32], parent: &dyn Fn(u32) -> Option<u32>) -> Option<Vec<u32>> {
    let mut best: Option<Vec<u32>> = None;
    for &start in list {
        if parent(start).is_some_and(|p| list.contains(&p)) {
            continue;
        }
        let mut chain = vec![start];
        while let Some(&c) = list.iter().find(|&&c| parent(c) == chain.last().copied()) {
            chain.push(c);
        }
        if chain.len() >= 2 && best.as_ref().is_none_or(|b| chain.len() > b.len()) {
            best = Some(chain);
        }
    }
    best
}

/// The nodes on the tree path from `a` to `b`, both included, in order.
fn tree_path(a: u32, b: u32, parent: &dyn Fn(u32) -> Option<u32>) -> Vec<u32> {
    let up = |x: u32| std::iter::successors(Some(x), |&y| parent(y)).collect::<Vec<u32>>();
    let (ua, ub) = (up(a), up(b));
    let Some(common) = ua.iter().copied().find(|x| ub.contains(x)) else { return Vec::new() };
    let mut path: Vec<u32> = ua.iter().copied().take_while(|&x| x != common).collect();
    path.push(common);
    let down: Vec<u32> = ub.iter().copied().take_while(|&x| x != common).collect();
    path.extend(down.into_iter().rev());
    path
}

/// Checks, facing, lengths and confidence of a mapping.
fn finish(nodes: [Option<u32>; 22], how: [Option<How>; 22], rest: &[Mat4], skel: &super::Skeleton) -> RigMap {
    let pos = |b: Bone| nodes[b].map(|i| rest[i as usize].w_axis.truncate());
    let parent_chain = |a: Bone, d: Bone| match (nodes[a], nodes[d]) {
        (Some(a), Some(d)) => {
            std::iter::successors(skel.nodes[d as usize].parent, |&p| skel.nodes[p as usize].parent).any(|x| x == a)
        }
        _ => true,
    };
    let mut checks = Vec::new();
    let up = Vec3::Y;
    // Forward: from the feet to the toes, else +Z.
    let mut fwd = Vec3::ZERO;
    for s in 0..2 {
        if let (Some(f), Some(t)) = (pos(side_base(s) + FOOT), pos(side_base(s) + TOES)) {
            fwd += (t - f) * Vec3::new(1.0, 0.0, 1.0);
        }
    }
    let forward = fwd.try_normalize().unwrap_or(Vec3::Z);
    // Upright: hips above the feet, head above the hips, spine within 45 degrees of up.
    if let (Some(h), Some(hd)) = (pos(HIPS), pos(HEAD)) {
        let d = hd - h;
        let angle = d.angle_between(up).to_degrees();
        let feet_below = (0..2).all(|s| pos(side_base(s) + FOOT).is_none_or(|f| f.y < h.y));
        let ok = d.length() > 0.0 && angle <= 45.0 && feet_below;
        checks.push(Check {
            name: "upright",
            ok,
            detail: if ok {
                format!("hips to head {angle:.0} degrees from up, feet below the hips")
            } else if !feet_below {
                "the feet are not below the hips".to_string()
            } else {
                format!("the spine runs {angle:.0} degrees from up (hips to head), not upright")
            },
        });
    }
    // Chains: each limb parent to child.
    let mut broken = Vec::new();
    for s in 0..2 {
        let b = side_base(s);
        for (a, d) in
            [(THIGH, SHIN), (SHIN, FOOT), (FOOT, TOES), (SHOULDER, UPPER_ARM), (UPPER_ARM, FOREARM), (FOREARM, HAND)]
        {
            if !parent_chain(b + a, b + d) {
                broken.push(format!("{} is not below {}", BONES[b + d], BONES[b + a]));
            }
        }
    }
    for (a, d) in [(HIPS, SPINE), (NECK, HEAD), (HIPS, side_base(0) + THIGH), (HIPS, side_base(1) + THIGH)] {
        if !parent_chain(a, d) {
            broken.push(format!("{} is not below {}", BONES[d], BONES[a]));
        }
    }
    checks.push(Check {
        name: "chains",
        ok: broken.is_empty(),
        detail: if broken.is_empty() { "every limb runs parent to child".into() } else { broken.join("; ") },
    });
    // Sides: the left thigh on the character's left (up x forward).
    let left = up.cross(forward);
    if let (Some(l), Some(r)) = (pos(side_base(0) + THIGH), pos(side_base(1) + THIGH)) {
        let d = (l - r).dot(left);
        checks.push(Check {
            name: "sides",
            ok: d > 0.0,
            detail: if d > 0.0 {
                "thigh.L is on the character's left".into()
            } else {
                "thigh.L is on the character's right: the names' sides disagree with the rest pose".into()
            },
        });
    }
    let leg = |s: usize| -> Option<f32> {
        let b = side_base(s);
        Some(pos(b + THIGH)?.distance(pos(b + SHIN)?) + pos(b + SHIN)?.distance(pos(b + FOOT)?))
    };
    let legs: Vec<f32> = (0..2).filter_map(leg).collect();
    let leg_length = if legs.is_empty() { 0.0 } else { legs.iter().sum::<f32>() / legs.len() as f32 };
    let lowest_foot = (0..2).filter_map(|s| pos(side_base(s) + FOOT)).map(|p| p.y).fold(f32::INFINITY, f32::min);
    let hip_height = match pos(HIPS) {
        Some(h) if lowest_foot.is_finite() => h.y - lowest_foot,
        _ => 0.0,
    };
    let mapped: Vec<How> = how.iter().flatten().copied().collect();
    let score = if mapped.is_empty() {
        0.0
    } else {
        mapped.iter().map(|h| if *h == How::Chain { 0.8 } else { 1.0 }).sum::<f32>() / mapped.len() as f32
    };
    let passed = checks.iter().filter(|c| c.ok).count() as f32 / checks.len().max(1) as f32;
    RigMap {
        nodes,
        how,
        checks,
        confidence: score * passed,
        forward: forward.to_array(),
        up: up.to_array(),
        hip_height,
        leg_length,
    }
}

/// Apply an override file over `map`: `[bones]` with `canonical = "node name"`, `""` unmaps.
/// Errors name the file, the line and the unknown bone or node.
pub fn apply_overrides(model: &Model, map: RigMap, path: &Path) -> Result<RigMap> {
    let text = std::fs::read_to_string(path).map_err(|source| AssetError::Io { path: path.to_path_buf(), source })?;
    let err = |msg: String| AssetError::invalid(path, msg);
    let line_of = |key: &str| {
        text.lines().position(|l| l.trim_start().trim_start_matches('"').starts_with(key)).map_or(0, |i| i + 1)
    };
    let doc: toml::Table = text.parse().map_err(|e: toml::de::Error| {
        let line = e.span().map_or(0, |s| text[..s.start.min(text.len())].lines().count().max(1));
        err(format!("line {line}: {}", e.message()))
    })?;
    for key in doc.keys() {
        if key != "bones" {
            return Err(err(format!("line {}: unknown table '{key}' (expected [bones])", line_of(key))));
        }
    }
    let Some(bones) = doc.get("bones") else { return Ok(map) };
    let Some(bones) = bones.as_table() else {
        return Err(err(format!("line {}: 'bones' must be a table", line_of("bones"))));
    };
    let mut nodes = map.nodes;
    let mut how = map.how;
    for (k, v) in bones {
        let l = line_of(k);
        let b = BONES
            .iter()
            .position(|x| x == k)
            .ok_or_else(|| err(format!("line {l}: unknown bone '{k}' (canonical bones: {})", BONES.join(", "))))?;
        let name = v.as_str().ok_or_else(|| err(format!("line {l}: {k} must be a node name (a string)")))?;
        if name.is_empty() {
            nodes[b] = None;
            how[b] = None;
            continue;
        }
        let node = model
            .skeleton
            .find(name)
            .ok_or_else(|| err(format!("line {l}: {k} = \"{name}\": no node of that name in {}", model.source)))?;
        nodes[b] = Some(node);
        how[b] = Some(How::File);
    }
    let skel = &model.skeleton;
    let local: Vec<super::Transform> = skel.nodes.iter().map(|x| x.rest).collect();
    let mut rest = vec![Mat4::IDENTITY; skel.nodes.len()];
    crate::anim::local_to_model(skel, &local, &mut rest);
    Ok(finish(nodes, how, &rest, skel))
}

/// The mapping of a model: automatic, then the override file if given.
pub fn map_with(model: &Model, overrides: Option<&Path>) -> Result<RigMap> {
    let m = map(model);
    match overrides {
        Some(p) => apply_overrides(model, m, p),
        None => Ok(m),
    }
}

#[path = "rig_names.rs"]
mod names;
#[cfg(test)]
use names::words;
use names::{role_of, Class, Named};

#[cfg(test)]
#[path = "rig_tests.rs"]
mod tests;
