//! Tests of `crowd::scene`: shipped files, defaults, and the exact error texts.

use super::*;

fn err(text: &str) -> String {
    parse(text, Path::new("scenes/bad.toml")).unwrap_err().to_string()
}

const MINIMAL: &str = "[[crowd]]\ncharacter = \"builtin:humanoid\"\n";

#[test]
fn scene_shipped_files_parse() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    for name in ["default", "small", "large", "fox"] {
        let s = load(&dir.join(format!("{name}.toml"))).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(s.name, name);
        assert!(!s.crowds.is_empty());
    }
    let d = default_scene();
    let n: u32 = d.crowds.iter().map(|c| c.count).sum();
    assert!(n >= 5000, "default scene has {n} agents");
    assert_eq!(d.crowds[0].clips.walk.speed, Some(builtin::WALK_SPEED_MPS));
    assert_eq!(d.crowds[0].feet, ["toe.L", "toe.R"]);
    let large = load(&dir.join("large.toml")).unwrap();
    assert_eq!(large.crowds.iter().map(|c| c.count).sum::<u32>(), 20_000);
    let fox = load(&dir.join("fox.toml")).unwrap();
    assert!(Path::new(&fox.crowds[0].character).is_file());
    assert_eq!(fox.crowds[0].roles().len(), 3);
}

#[test]
fn scene_defaults_fill_a_minimal_file() {
    let s = parse(MINIMAL, Path::new("x.toml")).unwrap();
    assert_eq!(s.resolution, [1280, 720]);
    assert_eq!(s.crowds[0].placement, Placement::Grid);
    let r = s.crowds[0].roles();
    assert_eq!(r.iter().map(|r| r.name.as_str()).collect::<Vec<_>>(), ["idle", "walk", "run"]);
    assert_eq!(r[2].speed, builtin::RUN_SPEED_MPS);
}

#[test]
fn scene_unknown_key_names_file_line_and_key() {
    let text = format!("name = \"x\"\n\n{MINIMAL}count = 3\nspeeed = [1.0, 2.0]\n");
    assert_eq!(err(&text), "scenes/bad.toml:6:1: unknown key 'speeed' in [[crowd]]");
    let e = err("[camera]\neye = [0.0, 1.0, 2.0]\nfov = 3.0\n");
    assert_eq!(e, "scenes/bad.toml:3:1: unknown key 'fov' in [camera]");
    let e = err("colour = 1\n");
    assert_eq!(e, "scenes/bad.toml:1:1: unknown key 'colour' in the top level");
}

#[test]
fn scene_wrong_type_names_key() {
    let e = err(&format!("{MINIMAL}count = \"ten\"\n"));
    assert!(e.starts_with("scenes/bad.toml:3:9: crowd.count: invalid type: string"), "{e}");
    let e = err("[terrain]\nsize = true\n");
    assert!(e.starts_with("scenes/bad.toml:2:8: terrain.size: invalid type: boolean"), "{e}");
}

#[test]
fn scene_bad_values_name_line_and_key() {
    let e = err(&format!("seed = 3\n{MINIMAL}count = 0\n"));
    assert_eq!(e, "scenes/bad.toml:4: crowd.count: must be at least 1 (and at most 1000000)");
    let e = err(&format!("{MINIMAL}speed = [-1.0, 2.0]\n"));
    assert_eq!(e, "scenes/bad.toml:3: crowd.speed: must be [min, max] m/s with 0 <= min <= max");
    let e = err(&format!("{MINIMAL}speed = [2.0, 1.0]\n"));
    assert!(e.contains(":3: crowd.speed:"), "{e}");
    let e = err(&format!("{MINIMAL}placement = \"hex\"\n"));
    assert!(e.starts_with("scenes/bad.toml:3:13: crowd.placement: unknown variant `hex`"), "{e}");
    assert!(e.contains("grid") && e.contains("disc") && e.contains("random"), "{e}");
    let e = err("[terrain]\nsize = 10.0\n[[crowd]]\ncharacter = \"builtin:humanoid\"\ncount = 400\n");
    assert!(e.starts_with("scenes/bad.toml:3: crowd.spacing: the start area reaches"), "{e}");
    let e = err(&format!("[light]\nintensity = -1.0\n{MINIMAL}"));
    assert_eq!(e, "scenes/bad.toml:2: light.intensity: must be finite and >= 0");
    assert_eq!(err("name = \"x\"\n"), "scenes/bad.toml:1: crowd: at least one [[crowd]] is required");
}

#[test]
fn scene_skinning_keys_are_checked() {
    let ok = parse(&format!("{MINIMAL}skinning = \"dqs\"\nexplicit_from_lod = 2\n"), Path::new("s.toml")).unwrap();
    assert_eq!((ok.crowds[0].skinning, ok.crowds[0].explicit_from()), (SkinningMode::Dqs, Some(2)));
    let all = parse(&format!("{MINIMAL}skinning = \"explicit\"\n"), Path::new("s.toml")).unwrap();
    assert_eq!(all.crowds[0].explicit_from(), Some(0));
    assert_eq!(parse(MINIMAL, Path::new("s.toml")).unwrap().crowds[0].explicit_from(), None);
    let e = err(&format!("{MINIMAL}explicit_from_lod = 4\n"));
    assert_eq!(e, "scenes/bad.toml:3: crowd.explicit_from_lod: must be a LOD from 0 to 3");
    let e = err(&format!("{MINIMAL}skinning = \"explicit\"\nexplicit_from_lod = 1\n"));
    assert!(e.starts_with("scenes/bad.toml:4: crowd.explicit_from_lod: skinning = \"explicit\" already"), "{e}");
    let e = err(&format!("{MINIMAL}skinning = \"quaternion\"\n"));
    assert!(e.starts_with("scenes/bad.toml:3:12: crowd.skinning: unknown variant `quaternion`"), "{e}");
    let e = err(&format!("{MINIMAL}skinning = \"explicit\"\nvertex_anim_bits = 12\n"));
    assert_eq!(e, "scenes/bad.toml:4: crowd.vertex_anim_bits: must be 16 or 32");
    let e = err(&format!("{MINIMAL}vertex_anim_fps = 0.0\n"));
    assert_eq!(e, "scenes/bad.toml:3: crowd.vertex_anim_fps: must be 1 to 240 samples per second");
}

#[test]
fn scene_second_crowd_errors_point_at_it() {
    let text = format!("{MINIMAL}count = 5\n{MINIMAL}count = 0\n");
    assert!(err(&text).starts_with("scenes/bad.toml:6: crowd.count:"), "{}", err(&text));
    let text = format!("{MINIMAL}[crowd.clips]\nwalk = {{ speed = -1.0 }}\n");
    assert!(err(&text).starts_with("scenes/bad.toml:4: crowd.clips.walk.speed:"), "{}", err(&text));
    for g in ["0.0", "1.5", "nan"] {
        let text = format!("{MINIMAL}[crowd.clips]\ngait_blend = {g}\n");
        assert_eq!(err(&text), "scenes/bad.toml:4: crowd.clips.gait_blend: must be above 0 and at most 1", "{g}");
    }
    let text = format!("{MINIMAL}rig = \"nope.toml\"\n");
    assert_eq!(err(&text), "scenes/bad.toml:3: crowd.rig: no such file: scenes/nope.toml");
}

#[test]
fn scene_missing_character_file() {
    let e = err("[[crowd]]\ncharacter = \"nope/missing.glb\"\n");
    assert_eq!(e, "scenes/bad.toml:2: crowd.character: no such file: scenes/nope/missing.glb");
    let e = err("[[crowd]]\ncharacter = \"builtin:robot\"\n");
    assert!(e.contains(":2: crowd.character: unknown built-in 'robot'"), "{e}");
    let e = err("[[crowd]]\ncount = 3\n");
    assert!(e.starts_with("scenes/bad.toml:1: crowd.character: required"), "{e}");
}

#[test]
fn scene_gltf_crowd_needs_clip_names() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let text = "[[crowd]]\ncharacter = \"../../shared/assets/gltf/Fox/Fox.glb\"\n";
    let e = parse(text, &dir.join("t.toml")).unwrap_err().to_string();
    assert!(e.ends_with(":1: crowd.clips.idle: a clip name is required for a glTF character"), "{e}");
}

#[test]
fn scene_syntax_error_has_position() {
    let e = err("name = \"x\nseed = 1\n");
    assert!(e.starts_with("scenes/bad.toml:1:"), "{e}");
    assert!(!e.contains('\n'));
}

#[test]
fn scene_actions_and_masks_parse_and_errors_name_the_line() {
    let text = format!(
        "{MINIMAL}[crowd.masks]\narms = {{ include = [\"shoulder.L\", \"shoulder.R\"] }}\n\n[[crowd.actions]]\nclip = \"wave\"\n\n[[crowd.actions]]\nclip = \"look_around\"\nmask = \"head\"\nprobability = 0.5\nduration = [1.0, 2.0]\n"
    );
    let s = parse(&text, Path::new("s.toml")).unwrap();
    let c = &s.crowds[0];
    assert_eq!(c.actions.len(), 2);
    assert_eq!((c.actions[0].mask.as_str(), c.actions[1].probability), ("upper", 0.5));
    assert_eq!(c.key_lines["masks.arms"], 4);
    assert_eq!((c.key_lines["actions#0.clip"], c.key_lines["actions#1.mask"]), (7, 11));
    assert_eq!(c.masks["arms"].include, ["shoulder.L", "shoulder.R"]);
    let bad = format!(
        "{MINIMAL}[[crowd.actions]]\nclip = \"wave\"\n\n[[crowd.actions]]\nclip = \"aim\"\nprobability = 1.5\n"
    );
    assert_eq!(
        err(&bad),
        "scenes/bad.toml:8: crowd.actions[1].probability: 1.5 is outside [0, 1] (a chance per second)"
    );
    let bad = format!("{MINIMAL}[[crowd.actions]]\nmask = \"upper\"\n");
    assert!(err(&bad).starts_with("scenes/bad.toml:3: crowd.actions[0].clip: required"), "{}", err(&bad));
    let bad = format!("{MINIMAL}[[crowd.actions]]\nclip = \"wave\"\nduration = [3.0, 1.0]\n");
    assert!(err(&bad).starts_with("scenes/bad.toml:5: crowd.actions[0].duration"), "{}", err(&bad));
    let bad = format!("{MINIMAL}[[crowd.actions]]\nclip = \"wave\"\nchance = 0.2\n");
    assert!(err(&bad).contains("unknown key 'chance'"), "{}", err(&bad));
}
