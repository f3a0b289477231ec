use super::*;
use crate::anim::{local_to_model, sample_clip};
use glam::Mat3;

/// Three joints and an end site; the root's rotation channels in the order given.
fn three_joints(root_rotations: &str, frame1: &str) -> String {
    format!(
        "HIERARCHY
ROOT A
{{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition {root_rotations}
  JOINT B
  {{
    OFFSET 0 1 0
    CHANNELS 3 Xrotation Yrotation Zrotation
    JOINT C
    {{
      OFFSET 0 1 0
      CHANNELS 3 Yrotation Xrotation Zrotation
      End Site
      {{
        OFFSET 0 0.5 0
      }}
    }}
  }}
}}
MOTION
Frames: 2
Frame Time: 0.5
0 0 0 0 0 0 0 0 0 0 0 0
{frame1}
"
    )
}

fn posed(m: &Model, t: f32) -> Vec<Mat4> {
    let mut local = vec![Transform::IDENTITY; m.skeleton.nodes.len()];
    sample_clip(&m.skeleton, &m.clips[0], t, &mut local);
    let mut g = vec![Mat4::IDENTITY; local.len()];
    local_to_model(&m.skeleton, &local, &mut g);
    g
}

fn close(a: Vec3, b: Vec3) -> bool {
    a.distance(b) < 1e-5
}

#[test]
fn euler_channels_compose_in_the_listed_order() {
    // Frame 1: root at (1, 2, 3) turned by its first listed rotation 90, its second 90; B
    // turned X 90; C turned Z 90 (its Y and X 0).
    let frame1 = "1 2 3 90 90 0 90 0 0 0 0 90";
    let zx = parse(Path::new("zx.bvh"), &three_joints("Zrotation Xrotation Yrotation", frame1), Some(1.0)).unwrap();
    assert_eq!(zx.skeleton.nodes.len(), 4);
    assert_eq!(zx.skeleton.nodes[3].name, "C_End");
    let g = posed(&zx, 0.5);
    // By hand: Rz90 takes x to y and y to -x; Rx90 takes y to z and z to -y. Root R = Rz Rx:
    // B = (1,2,3) + Rz Rx (0,1,0) = (1,2,3) + Rz (0,0,1) = (1,2,4).
    // C = B + Rz Rx Rx (0,1,0) = B + Rz Rx (0,0,1) = B + Rz (0,-1,0) = B + (1,0,0) = (2,2,4).
    // End = C + Rz Rx Rx Rz (0,.5,0) = C + Rz Rx Rx (-.5,0,0) = C + Rz (-.5,0,0) = C + (0,-.5,0).
    let p = |i: usize| g[i].w_axis.truncate();
    assert!(close(p(0), Vec3::new(1.0, 2.0, 3.0)), "{}", p(0));
    assert!(close(p(1), Vec3::new(1.0, 2.0, 4.0)), "{}", p(1));
    assert!(close(p(2), Vec3::new(2.0, 2.0, 4.0)), "{}", p(2));
    assert!(close(p(3), Vec3::new(2.0, 1.5, 4.0)), "{}", p(3));
    // The root's whole matrix, by hand: Rz Rx sends x to y, y to z (Rx) then to z (Rz), z to -y then to x.
    let root = Mat3::from_cols(Vec3::Y, Vec3::Z, Vec3::X);
    assert!(Mat3::from_mat4(g[0]).abs_diff_eq(root, 1e-6), "{:?}", g[0]);

    // The same values with the root's channels listed X then Z: R = Rx Rz.
    let xz = parse(Path::new("xz.bvh"), &three_joints("Xrotation Zrotation Yrotation", frame1), Some(1.0)).unwrap();
    let g = posed(&xz, 0.5);
    // Rx Rz: x -> y -> z, y -> -x -> -x, z -> z -> -y. B = (1,2,3) + Rx Rz (0,1,0) = (0,2,3).
    let root = Mat3::from_cols(Vec3::Z, -Vec3::X, -Vec3::Y);
    assert!(Mat3::from_mat4(g[0]).abs_diff_eq(root, 1e-6), "{:?}", g[0]);
    assert!(close(g[1].w_axis.truncate(), Vec3::new(0.0, 2.0, 3.0)), "{}", g[1].w_axis);
    // Frame 0 is the rest pose; halfway is a blend of the two frames.
    let g0 = posed(&xz, 0.0);
    assert!(close(g0[3].w_axis.truncate(), Vec3::new(0.0, 2.5, 0.0)));
    assert_eq!(xz.clips[0].duration, 0.5);
    assert_eq!(xz.clips[0].name.as_deref(), Some("xz"));
}

#[test]
fn scale_multiplies_every_length_and_position() {
    let frame1 = "1 2 3 0 0 0 0 0 0 0 0 0";
    let text = three_joints("Zrotation Xrotation Yrotation", frame1);
    let m = parse(Path::new("s.bvh"), &text, Some(0.01)).unwrap();
    let g = posed(&m, 0.5);
    assert!(close(g[3].w_axis.truncate(), Vec3::new(0.01, 0.045, 0.03)), "{}", g[3].w_axis);
    assert!(m.notes[0].contains("--bvh-scale"), "{:?}", m.notes);
    assert!(parse(Path::new("s.bvh"), &text, Some(0.0)).unwrap_err().to_string().contains("--bvh-scale"));
}

#[test]
fn units_are_detected_from_the_height() {
    let name = |h: f32| detect_unit(h).unwrap().name;
    assert_eq!(name(1.75), "metres");
    assert_eq!(name(172.0), "centimetres");
    assert_eq!(name(1800.0), "millimetres");
    assert_eq!(name(68.0), "inches");
    assert_eq!(name(5.8), "feet");
    assert!(name(30.0).starts_with("CMU"));
    assert!(detect_unit(0.0).is_none() && detect_unit(f32::NAN).is_none());
}

fn cmu(file: &str) -> Model {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/assets/bvh").join(file);
    assert!(path.is_file(), "test asset missing: looked for {}", path.display());
    import(&path, None).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn the_cmu_takes_load_with_their_joints_frames_and_frame_time() {
    for (file, frames) in [("cmu_131_01_start_walk_stop.bvh", 994), ("cmu_131_03_start_hop_stop.bvh", 1102)] {
        let m = cmu(file);
        let joints = m.skeleton.nodes.iter().filter(|n| !n.name.ends_with("_End")).count();
        assert_eq!(joints, 31, "{file}");
        assert_eq!(m.clips.len(), 1);
        let c = &m.clips[0];
        assert!(c.channels.iter().all(|ch| ch.times.len() == frames), "{file}");
        let dt = c.channels[0].times[1] - c.channels[0].times[0];
        assert!((dt - 0.0083333).abs() < 1e-6, "{file}: frame time {dt}");
        assert!((c.duration - (frames - 1) as f32 * 0.0083333).abs() < 1e-3);
        // 6 root channels and 3 per other joint: one translation and 31 rotation channels.
        let t = c.channels.iter().filter(|ch| ch.path == ChannelPath::Translation).count();
        assert_eq!((t, c.channels.len() - t), (1, 31), "{file}");
        assert!(m.notes[0].contains("CMU"), "{:?}", m.notes);
        // A person: hips about a metre up at the first frame, feet near the ground.
        let g = posed(&m, 0.0);
        let (lo, hi) =
            g.iter().fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), m| (a.min(m.w_axis.y), b.max(m.w_axis.y)));
        assert!(hi - lo > 1.4 && hi - lo < 2.0, "{file}: standing height {} m", hi - lo);
    }
}

/// A small valid file with line numbers the malformed cases refer to.
const SMALL: &str = "HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation
  JOINT Leg
  {
    OFFSET 0 -1 0
    CHANNELS 3 Zrotation Yrotation Xrotation
    End Site
    {
      OFFSET 0 -1 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.1
0 1 0 0 0 0 0 0 0
0 1 0 10 20 30 40 50 60
";

fn error_of(text: &str) -> String {
    parse(Path::new("bad.bvh"), text, None).unwrap_err().to_string()
}

#[test]
fn the_small_file_parses() {
    let m = parse(Path::new("small.bvh"), SMALL, Some(1.0)).unwrap();
    assert_eq!(m.skeleton.nodes.len(), 3);
    assert_eq!(m.clips[0].channels.len(), 3);
}

#[test]
fn malformed_files_name_the_line() {
    let cases: Vec<(String, &str, &str)> = vec![
        // A missing opening brace.
        (
            SMALL.replacen("  {\n    OFFSET 0 -1 0\n    CHANNELS", "    OFFSET 0 -1 0\n    CHANNELS", 1),
            "line 7",
            "expected '{'",
        ),
        // A missing closing brace: MOTION comes inside Hips.
        (SMALL.replacen("  }\n}\nMOTION", "  }\nMOTION", 1), "line 15", "MOTION before the '}'"),
        // A frame line one value short, and one too long.
        (SMALL.replacen("40 50 60", "40 50", 1), "line 20", "8 values; the hierarchy has 9 channels"),
        (SMALL.replacen("40 50 60", "40 50 60 70", 1), "line 20", "10 values"),
        // Non-numeric and non-finite values.
        (SMALL.replacen("40 50 60", "40 fifty 60", 1), "line 20", "'fifty' is not a number"),
        (SMALL.replacen("40 50 60", "40 NaN 60", 1), "line 20", "not finite"),
        (
            SMALL.replacen("OFFSET 0 -1 0\n    CHANNELS", "OFFSET 0 x 0\n    CHANNELS", 1),
            "line 8",
            "OFFSET needs three numbers",
        ),
        // Zero and negative frame times.
        (SMALL.replacen("Frame Time: 0.1", "Frame Time: 0", 1), "line 18", "must be positive"),
        (SMALL.replacen("Frame Time: 0.1", "Frame Time: -0.1", 1), "line 18", "must be positive"),
        // An end site with children, and with channels.
        (
            SMALL.replacen("      OFFSET 0 -1 0\n", "      OFFSET 0 -1 0\n      JOINT Toe\n", 1),
            "line 13",
            "End Site (line 10) has children",
        ),
        (
            SMALL.replacen("      OFFSET 0 -1 0\n", "      OFFSET 0 -1 0\n      CHANNELS 1 Xrotation\n", 1),
            "line 13",
            "has CHANNELS",
        ),
        // Truncation: in the motion, in the hierarchy, and a channel count not matching its names.
        (SMALL.replacen("0 1 0 10 20 30 40 50 60\n", "", 1), "line 19", "truncated: 'Frames: 2' but 1 frame lines"),
        (SMALL[..SMALL.find("    End Site").unwrap()].to_string(), "line 9", "ends inside 'Leg'"),
        (SMALL.replacen("CHANNELS 3 Zrotation", "CHANNELS 4 Zrotation", 1), "line 9", "fewer names"),
        (
            SMALL.replacen("Zrotation Yrotation Xrotation\n  JOINT", "Zrotation Yrotation Wrotation\n  JOINT", 1),
            "line 5",
            "unknown channel 'Wrotation'",
        ),
        (SMALL.replacen("Frames: 2", "Frames: two", 1), "line 17", "whole number"),
        (SMALL.replacen("Frames: 2", "Frames: 0", 1), "line 17", "no motion"),
        (String::new(), "line 1", "empty file"),
        ("HIERARCHY\nMOTION\nFrames: 1\nFrame Time: 1\n\n".into(), "line 2", "no ROOT"),
    ];
    for (text, line, what) in cases {
        let e = error_of(&text);
        assert!(e.starts_with("bad.bvh: ") && e.contains(line) && e.contains(what), "wanted {line}, {what}: got {e}");
        assert_eq!(e.lines().count(), 1, "{e}");
    }
}
