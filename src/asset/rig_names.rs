//! Reading joint names for the rig mapping (asset::rig): words, side, and the part a name
//! says outright.

use super::{Bone, FOOT, FOREARM, HAND, HEAD, HIPS, SHIN, SHOULDER, THIGH, TOES, UPPER_ARM};

/// Which class of body part a name key belongs to, and the bone it names outright.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Class {
    Leg,
    Arm,
    Finger,
    Spine,
    Neck,
    Head,
    Hips,
    Other,
}

/// A node's reading of its name.
#[derive(Clone, Debug)]
pub(super) struct Named {
    /// 0 left, 1 right, None centre.
    pub(super) side: Option<usize>,
    pub(super) class: Class,
    /// The per-side bone (SHOULDER..TOES) or centre bone (HIPS..HEAD) it names, if any.
    pub(super) role: Option<Bone>,
}

/// Lower-case words of a name: namespace prefix dropped, split at separators, camel case and
/// letter-digit boundaries.
pub(super) fn words(name: &str) -> Vec<String> {
    let name = name.rsplit(':').next().unwrap_or(name);
    let mut out = Vec::new();
    let mut cur = String::new();
    let chars: Vec<char> = name.chars().collect();
    for (i, &c) in chars.iter().enumerate() {
        if !c.is_alphanumeric() {
            if !cur.is_empty() {
                out.push(std::mem::take(&mut cur));
            }
            continue;
        }
        if let Some(&p) = cur.chars().last().as_ref() {
            let next_lower = chars.get(i + 1).is_some_and(|n| n.is_lowercase());
            let boundary = (p.is_lowercase() && c.is_uppercase())
                || (p.is_uppercase() && c.is_uppercase() && next_lower)
                || (p.is_ascii_digit() != c.is_ascii_digit());
            if boundary {
                out.push(std::mem::take(&mut cur));
            }
        }
        cur.push(c);
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out.into_iter().map(|w| w.to_lowercase()).collect()
}

/// Keys that name a part outright: (key, class, role).
const KEYS: &[(&str, Class, Option<Bone>)] = &[
    ("hips", Class::Hips, Some(HIPS)),
    ("pelvis", Class::Hips, Some(HIPS)),
    ("hip", Class::Hips, Some(HIPS)),
    ("spine", Class::Spine, None),
    ("lowerback", Class::Spine, None),
    ("abdomen", Class::Spine, None),
    ("torso", Class::Spine, None),
    ("chest", Class::Spine, None),
    ("upperchest", Class::Spine, None),
    ("body", Class::Spine, None),
    ("neck", Class::Neck, None),
    ("lowerneck", Class::Neck, None),
    ("upperneck", Class::Neck, None),
    ("head", Class::Head, Some(HEAD)),
    ("thigh", Class::Leg, Some(THIGH)),
    ("upleg", Class::Leg, Some(THIGH)),
    ("upperleg", Class::Leg, Some(THIGH)),
    ("hipjoint", Class::Leg, None),
    ("shin", Class::Leg, Some(SHIN)),
    ("calf", Class::Leg, Some(SHIN)),
    ("knee", Class::Leg, Some(SHIN)),
    ("lowerleg", Class::Leg, Some(SHIN)),
    ("leg", Class::Leg, None),
    ("foot", Class::Leg, Some(FOOT)),
    ("ankle", Class::Leg, Some(FOOT)),
    ("toe", Class::Leg, Some(TOES)),
    ("toes", Class::Leg, Some(TOES)),
    ("toebase", Class::Leg, Some(TOES)),
    ("ball", Class::Leg, Some(TOES)),
    ("clavicle", Class::Arm, Some(SHOULDER)),
    ("collar", Class::Arm, Some(SHOULDER)),
    ("shoulder", Class::Arm, None),
    ("arm", Class::Arm, None),
    ("upperarm", Class::Arm, Some(UPPER_ARM)),
    ("forearm", Class::Arm, Some(FOREARM)),
    ("lowerarm", Class::Arm, Some(FOREARM)),
    ("elbow", Class::Arm, Some(FOREARM)),
    ("wrist", Class::Arm, Some(HAND)),
    ("hand", Class::Arm, Some(HAND)),
];

/// Words that say a node is a finger (never an arm bone) or an end marker.
const FINGER_WORDS: &[&str] =
    &["finger", "fingers", "thumb", "index", "middle", "ring", "pinky", "little", "claw", "end", "site", "top", "tip"];

/// Words that say nothing about the part.
const NOISE: &[&str] = &["joint", "bone", "skeleton", "b", "def", "mixamorig", "bip", "bip01", "jnt", "j"];

/// What a node's name says (see the module docs).
pub(super) fn role_of(name: &str) -> Named {
    let mut side = None;
    let mut rest: Vec<String> = Vec::new();
    for w in words(name) {
        match w.as_str() {
            "l" | "left" => side = Some(0),
            "r" | "right" => side = Some(1),
            _ if NOISE.contains(&w.as_str()) || w.chars().all(|c| c.is_ascii_digit()) => {}
            _ => rest.push(w),
        }
    }
    if rest.iter().any(|w| FINGER_WORDS.contains(&w.as_str())) {
        return Named { side, class: Class::Finger, role: None };
    }
    let key: String = rest.concat();
    let find = |k: &str| KEYS.iter().find(|e| e.0 == k).copied();
    let mut hit = find(&key);
    // A fused side letter: CMU's `lhand`, `LHipJoint` (words "l", "hip", "joint" already
    // split; "lhand" is one word).
    if hit.is_none() && side.is_none() && key.len() > 1 {
        let (first, tail) = key.split_at(1);
        if let (Some(s), Some(h)) = (
            match first {
                "l" => Some(0),
                "r" => Some(1),
                _ => None,
            },
            find(tail),
        ) {
            side = Some(s);
            hit = Some(h);
        }
    }
    match hit {
        Some((_, class, role)) => {
            // A sided hip is a leg bone (CMU's LeftHip is the thigh's joint); the centre "hip" the hips.
            if class == Class::Hips && side.is_some() {
                return Named { side, class: Class::Leg, role: Some(THIGH) };
            }
            Named { side, class, role }
        }
        None => Named { side, class: Class::Other, role: None },
    }
}
