use super::*;
use crate::asset::{Material, SkelNode, Skeleton, Transform};

fn shared(rel: &str) -> Model {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/assets").join(rel);
    assert!(p.exists(), "test asset missing: looked for {}", p.display());
    crate::asset::load(p.to_str().unwrap()).unwrap_or_else(|e| panic!("{e}"))
}

fn name_of(m: &Model, r: &RigMap, b: &str) -> Option<String> {
    let i = BONES.iter().position(|x| *x == b).unwrap();
    r.get(i).map(|n| m.skeleton.nodes[n as usize].name.clone())
}

/// The asset, and (canonical bone, expected node) pairs.
fn expect(m: &Model, pairs: &[(&str, &str)]) -> RigMap {
    let r = map(m);
    assert!(r.is_humanoid(), "{}: {:?} {:?}", m.source, r.not_humanoid_reason(), r.checks);
    for (b, want) in pairs {
        assert_eq!(name_of(m, &r, b).as_deref(), Some(*want), "{}: {b}", m.source);
    }
    r
}

#[test]
fn the_builtin_maps_every_bone_by_name_with_full_confidence() {
    let m = crate::asset::builtin::build_humanoid();
    let r = expect(&m, &[("hips", "hips"), ("chest", "chest"), ("shoulder.L", "shoulder.L"), ("toes.R", "toe.R")]);
    assert!(
        r.missing_optional().contains(&"upper_chest") && r.missing_optional().len() == 1,
        "{:?}",
        r.missing_optional()
    );
    assert!(r.checks.iter().all(|c| c.ok), "{:?}", r.checks);
    assert!(r.confidence > 0.95, "{}", r.confidence);
    assert!((Vec3::from(r.forward) - Vec3::Z).length() < 0.2, "{:?}", r.forward);
}

#[test]
fn cesium_man_and_rigged_figure_map_by_their_numbered_chains() {
    for (file, prefix) in [("gltf/CesiumMan/CesiumMan.glb", "Skeleton_"), ("gltf/RiggedFigure/RiggedFigure.glb", "")] {
        let m = shared(file);
        let arm = if prefix.is_empty() {
            ["arm_joint_L_1", "arm_joint_L_2", "arm_joint_L_3"]
        } else {
            ["Skeleton_arm_joint_L__4_", "Skeleton_arm_joint_L__3_", "Skeleton_arm_joint_L__2_"]
        };
        let torso1 = format!("{prefix}torso_joint_1");
        let torso2 = format!("{prefix}torso_joint_2");
        let neck1 = format!("{prefix}neck_joint_1");
        let neck2 = format!("{prefix}neck_joint_2");
        let r = expect(
            &m,
            &[
                ("hips", &torso1),
                ("spine", &torso2),
                ("chest", "torso_joint_3"),
                ("neck", &neck1),
                ("head", &neck2),
                ("thigh.L", "leg_joint_L_1"),
                ("shin.L", "leg_joint_L_2"),
                ("foot.L", "leg_joint_L_3"),
                ("toes.L", "leg_joint_L_5"),
                ("foot.R", "leg_joint_R_3"),
                ("upper_arm.L", arm[0]),
                ("forearm.L", arm[1]),
                ("hand.L", arm[2]),
            ],
        );
        assert!(r.checks.iter().all(|c| c.ok), "{file}: {:?}", r.checks);
    }
}

#[test]
fn gobot_maps_with_its_separate_feet_reported() {
    let m = shared("gltf/Gobot/Gobot.glb");
    let r = expect(
        &m,
        &[
            ("hips", "Hips"),
            ("spine", "Body"),
            ("thigh.L", "UpperLeg.L"),
            ("shin.L", "LowerLeg.L"),
            ("foot.L", "Foot.L"),
            ("forearm.R", "LowerArm.R"),
            ("head", "Head"),
        ],
    );
    let chains = r.checks.iter().find(|c| c.name == "chains").unwrap();
    assert!(!chains.ok && chains.detail.contains("foot.L is not below shin.L"), "{chains:?}");
    assert!(r.missing_optional().contains(&"hand.L"));
}

#[test]
fn the_cmu_takes_map_collar_shoulder_elbow_wrist_in_chain_order() {
    for f in ["bvh/cmu_131_01_start_walk_stop.bvh", "bvh/cmu_131_03_start_hop_stop.bvh"] {
        let m = shared(f);
        let r = expect(
            &m,
            &[
                ("hips", "Hips"),
                ("spine", "lowerback"),
                ("chest", "Chest"),
                ("upper_chest", "Chest2"),
                ("neck", "Neck"),
                ("head", "Head"),
                ("shoulder.L", "LeftCollar"),
                ("upper_arm.L", "LeftShoulder"),
                ("forearm.L", "LeftElbow"),
                ("hand.L", "LeftWrist"),
                ("thigh.R", "RightHip"),
                ("shin.R", "RightKnee"),
                ("foot.R", "RightAnkle"),
                ("toes.R", "RightToe"),
            ],
        );
        assert!(r.missing_optional().is_empty(), "{:?}", r.missing_optional());
        assert!(r.checks.iter().all(|c| c.ok), "{f}: {:?}", r.checks);
    }
}

#[test]
fn the_fox_is_not_a_humanoid() {
    let m = shared("gltf/Fox/Fox.glb");
    let r = map(&m);
    let why = r.not_humanoid_reason().expect("the Fox mapped as a humanoid");
    assert!(why.starts_with("not a humanoid: ") && why.contains("degrees from up"), "{why}");
    let e = r.require_humanoid(&m).unwrap_err().to_string();
    assert!(e.contains("Fox.glb") && e.contains("not a humanoid"), "{e}");
    // A skeleton with no legs at all names what is missing.
    let m = shared("gltf/RiggedSimple/RiggedSimple.glb");
    let why = map(&m).not_humanoid_reason().unwrap();
    assert!(why.contains("missing") && why.contains("thigh.L"), "{why}");
}

/// A T-posed skeleton from (name, parent, offset) rows.
fn skeleton(rows: &[(&str, Option<usize>, [f32; 3])]) -> Model {
    let nodes = rows
        .iter()
        .enumerate()
        .map(|(i, (n, p, o))| SkelNode {
            name: n.to_string(),
            source_node: i,
            parent: p.map(|x| x as u32),
            rest: Transform { translation: Vec3::from(*o), ..Transform::IDENTITY },
        })
        .collect();
    let skel = Skeleton { nodes, skins: Vec::new(), palette: Vec::new() };
    Model::new("t".into(), skel, Vec::new(), Vec::new(), vec![Material::default()], Vec::new(), Vec::new())
}

/// The same body under a convention's names: hips, spine x3, neck, head, and per side
/// clavicle, upper arm, forearm, hand, thigh, shin, foot, toes.
fn body(names: [&str; 6], side: impl Fn(&str, usize) -> String, limb: [&str; 8]) -> (Model, Vec<String>) {
    let mut rows: Vec<(String, Option<usize>, [f32; 3])> = vec![
        (names[0].into(), None, [0.0, 1.0, 0.0]),
        (names[1].into(), Some(0), [0.0, 0.1, 0.0]),
        (names[2].into(), Some(1), [0.0, 0.15, 0.0]),
        (names[3].into(), Some(2), [0.0, 0.15, 0.0]),
        (names[4].into(), Some(3), [0.0, 0.1, 0.0]),
        (names[5].into(), Some(4), [0.0, 0.1, 0.0]),
    ];
    for s in 0..2 {
        let x = if s == 0 { 1.0 } else { -1.0 };
        let a = rows.len();
        for (k, off) in
            [[0.05 * x, 0.0, 0.0], [0.1 * x, 0.0, 0.0], [0.3 * x, 0.0, 0.0], [0.25 * x, 0.0, 0.0]].iter().enumerate()
        {
            rows.push((side(limb[k], s), Some(if k == 0 { 3 } else { a + k - 1 }), *off));
        }
        let l = rows.len();
        for (k, off) in
            [[0.1 * x, -0.05, 0.0], [0.0, -0.45, 0.0], [0.0, -0.42, 0.0], [0.0, -0.06, 0.12]].iter().enumerate()
        {
            rows.push((side(limb[4 + k], s), Some(if k == 0 { 0 } else { l + k - 1 }), *off));
        }
    }
    let names: Vec<String> = rows.iter().map(|r| r.0.clone()).collect();
    let r: Vec<(&str, Option<usize>, [f32; 3])> = rows.iter().map(|r| (r.0.as_str(), r.1, r.2)).collect();
    (skeleton(&r), names)
}

#[test]
fn common_conventions_map_every_bone() {
    let order = ["hips", "spine", "chest", "upper_chest", "neck", "head"];
    let limbs = ["shoulder", "upper_arm", "forearm", "hand", "thigh", "shin", "foot", "toes"];
    type Namer = Box<dyn Fn(&str, usize) -> String>;
    let cases: Vec<(&str, [&str; 6], Namer, [&str; 8])> = vec![
        (
            "Mixamo",
            [
                "mixamorig:Hips",
                "mixamorig:Spine",
                "mixamorig:Spine1",
                "mixamorig:Spine2",
                "mixamorig:Neck",
                "mixamorig:Head",
            ],
            Box::new(|b: &str, s| format!("mixamorig:{}{b}", ["Left", "Right"][s])),
            ["Shoulder", "Arm", "ForeArm", "Hand", "UpLeg", "Leg", "Foot", "ToeBase"],
        ),
        (
            "Unreal",
            ["pelvis", "spine_01", "spine_02", "spine_03", "neck_01", "head"],
            Box::new(|b: &str, s| format!("{b}_{}", ["l", "r"][s])),
            ["clavicle", "upperarm", "lowerarm", "hand", "thigh", "calf", "foot", "ball"],
        ),
        (
            "Blender",
            ["pelvis", "spine", "spine.001", "spine.002", "neck", "head"],
            Box::new(|b: &str, s| format!("{b}.{}", ["L", "R"][s])),
            ["shoulder", "upper_arm", "forearm", "hand", "thigh", "shin", "foot", "toe"],
        ),
        (
            "Blender _l/_r",
            ["Hips", "Spine", "Chest", "UpperChest", "Neck", "Head"],
            Box::new(|b: &str, s| format!("{b}_{}", ["l", "r"][s])),
            ["Shoulder", "UpperArm", "LowerArm", "Hand", "UpperLeg", "LowerLeg", "Foot", "Toes"],
        ),
    ];
    for (conv, centre, side, limb) in cases {
        let (m, names) = body(centre, side, limb);
        let r = map(&m);
        assert!(r.is_humanoid(), "{conv}: {:?}", r.not_humanoid_reason());
        assert!(r.checks.iter().all(|c| c.ok), "{conv}: {:?}", r.checks);
        for (k, b) in order.iter().enumerate() {
            assert_eq!(name_of(&m, &r, b).as_deref(), Some(names[k].as_str()), "{conv}: {b}");
        }
        for s in 0..2 {
            for (k, b) in limbs.iter().enumerate() {
                let canon = format!("{b}.{}", ["L", "R"][s]);
                assert_eq!(name_of(&m, &r, &canon).as_deref(), Some(names[6 + 8 * s + k].as_str()), "{conv}: {canon}");
            }
        }
    }
}

#[test]
fn mirrored_names_fail_the_sides_check() {
    let (m, _) = body(
        ["Hips", "Spine", "Chest", "UpperChest", "Neck", "Head"],
        |b: &str, s| format!("{b}_{}", ["r", "l"][s]),
        ["Shoulder", "UpperArm", "LowerArm", "Hand", "UpperLeg", "LowerLeg", "Foot", "Toes"],
    );
    let r = map(&m);
    let sides = r.checks.iter().find(|c| c.name == "sides").unwrap();
    assert!(!sides.ok, "{sides:?}");
    assert!(r.confidence < 0.9);
}

#[test]
fn an_override_file_sets_and_unmaps_bones_and_names_bad_lines() {
    let m = shared("gltf/CesiumMan/CesiumMan.glb");
    let dir = std::env::temp_dir().join(format!("horde-rig-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("rig.toml");
    std::fs::write(&f, "[bones]\n\"toes.L\" = \"\"\nchest = \"Skeleton_torso_joint_2\"\n").unwrap();
    let r = map_with(&m, Some(&f)).unwrap();
    assert_eq!(name_of(&m, &r, "toes.L"), None);
    assert_eq!(name_of(&m, &r, "chest").as_deref(), Some("Skeleton_torso_joint_2"));
    assert_eq!(r.how[CHEST], Some(How::File));
    std::fs::write(&f, "[bones]\nhips = \"torso_joint_1\"\n\nknee = \"x\"\n").unwrap();
    let e = map_with(&m, Some(&f)).unwrap_err().to_string();
    assert!(e.contains("rig.toml") && e.contains("line 2") && e.contains("no node"), "{e}");
    std::fs::write(&f, "[bones]\nknee = \"leg_joint_L_2\"\n").unwrap();
    let e = map_with(&m, Some(&f)).unwrap_err().to_string();
    assert!(e.contains("line 2") && e.contains("unknown bone 'knee'"), "{e}");
    std::fs::write(&f, "[bones\n").unwrap();
    assert!(map_with(&m, Some(&f)).unwrap_err().to_string().contains("line 1"));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn names_split_into_words_and_sides() {
    assert_eq!(words("mixamorig:LeftUpLeg"), ["left", "up", "leg"]);
    assert_eq!(words("LHipJoint"), ["l", "hip", "joint"]);
    assert_eq!(words("Skeleton_arm_joint_L__4_"), ["skeleton", "arm", "joint", "l", "4"]);
    assert_eq!(words("b_LeftForeArm_010"), ["b", "left", "fore", "arm", "010"]);
    let r = role_of("lhand");
    assert_eq!((r.side, r.class, r.role), (Some(0), Class::Arm, Some(HAND)));
    let r = role_of("LFingers");
    assert_eq!((r.side, r.class), (Some(0), Class::Finger));
    let r = role_of("LeftHip");
    assert_eq!((r.side, r.class, r.role), (Some(0), Class::Leg, Some(THIGH)));
    assert_eq!(role_of("Head_End").class, Class::Finger);
}
