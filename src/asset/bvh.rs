//! Biovision hierarchy (BVH) motion capture: a `.bvh` file into a [`Model`] with a skeleton,
//! one clip and no mesh.
//!
//! * **HIERARCHY**: `ROOT` and `JOINT` blocks with an `OFFSET` and `CHANNELS` (any order, any
//!   count of the six `X/Y/Zposition` and `X/Y/Zrotation`), and `End Site` blocks (an
//!   `OFFSET` only). Several `ROOT`s are allowed. Every joint and end site becomes a node
//!   (end sites are named `<parent>_End`): the rig needs them for the lengths of terminal
//!   bones (toes, head). Rest pose: translation `OFFSET`, no rotation.
//! * **MOTION**: `Frames: N`, `Frame Time: T` (seconds), then N lines of one value per channel
//!   in hierarchy order. A joint's local translation is `OFFSET` plus its position channels
//!   (missing axes 0); its rotation is the product of its rotation channels' axis rotations
//!   in the order the file lists them (`Zrotation Yrotation Xrotation` is `Rz * Ry * Rx`,
//!   column vectors: the last listed applies first), in degrees.
//! * **Units**: lengths are multiplied by a scale to metres: `--bvh-scale` when given, else
//!   detected from the rest skeleton's height ([`detect_unit`]), and the choice is kept in
//!   [`Model::notes`] so `info` says which.
//! * **Clip**: one, named after the file's stem, LINEAR keys at `frame * T`, duration
//!   `(N - 1) * T`. Rotation keys are kept in one hemisphere (q and -q are one rotation; a
//!   sign flip would make a blend take the long way round).
//! * **Skin**: every node is a joint of one skin with the rest pose as its bind pose, so
//!   `pose` reports the joints' world matrices as for a skinned file (there is no mesh).
//!
//! Errors name the line: a missing brace, a channel count that does not match a frame line,
//! non-numeric or non-finite values, a zero or negative frame time, an end site with children
//! or channels, truncation.

use super::{AssetError, Channel, ChannelPath, Clip, Interpolation, Model, PaletteEntry, Result, SkelNode, Skeleton};
use super::{Material, Skin, Transform, MAX_NODES};
use glam::{Mat4, Quat, Vec3, Vec4};
use std::path::Path;

/// One of the six channel kinds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Chan {
    Pos(usize),
    Rot(usize),
}

struct Joint {
    name: String,
    parent: Option<usize>,
    offset: Vec3,
    channels: Vec<Chan>,
    /// Where its first value sits in a frame line.
    first: usize,
}

/// A length unit a BVH file may be in, with its size in metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Unit {
    pub name: &'static str,
    pub metres: f32,
}

/// The units [`detect_unit`] chooses from. CMU's converted takes use the ASF files' own
/// length unit, 1/0.45 inch (their `:units length 0.45`).
pub const UNITS: [Unit; 6] = [
    Unit { name: "metres", metres: 1.0 },
    Unit { name: "centimetres", metres: 0.01 },
    Unit { name: "millimetres", metres: 0.001 },
    Unit { name: "inches", metres: 0.0254 },
    Unit { name: "feet", metres: 0.3048 },
    Unit { name: "CMU mocap units (1/0.45 inch)", metres: 0.0254 / 0.45 },
];

/// The standing height units are judged by, metres.
pub const TYPICAL_HEIGHT_M: f32 = 1.7;

/// The unit that makes a skeleton `height` (file units, rest pose, vertical extent of its
/// joints and end sites) closest to [`TYPICAL_HEIGHT_M`], by ratio. `None` for a height that
/// is zero or not finite.
pub fn detect_unit(height: f32) -> Option<Unit> {
    if !(height.is_finite() && height > 0.0) {
        return None;
    }
    let off = |u: &Unit| (height * u.metres / TYPICAL_HEIGHT_M).ln().abs();
    UNITS.iter().copied().min_by(|a, b| off(a).total_cmp(&off(b)))
}

/// Import a BVH file. `scale` is metres per file unit; `None` detects it.
pub fn import(path: &Path, scale: Option<f32>) -> Result<Model> {
    let bytes = std::fs::read(path).map_err(|source| AssetError::Io { path: path.to_path_buf(), source })?;
    let text = std::str::from_utf8(&bytes).map_err(|e| {
        let line = bytes[..e.valid_up_to()].iter().filter(|&&b| b == b'\n').count() + 1;
        AssetError::invalid(path, format!("line {line}: not UTF-8 text"))
    })?;
    parse(path, text, scale)
}

/// Parse BVH text; `path` names it in errors and its stem names the clip.
pub fn parse(path: &Path, text: &str, scale: Option<f32>) -> Result<Model> {
    let err = |line: usize, msg: String| AssetError::invalid(path, format!("line {line}: {msg}"));
    if let Some(s) = scale {
        if !(s.is_finite() && s > 0.0) {
            return Err(AssetError::invalid(path, format!("--bvh-scale {s} must be a positive number")));
        }
    }
    let mut toks = Tokens::new(text);
    let (l, first) = toks.next().ok_or_else(|| err(1, "empty file: expected HIERARCHY".into()))?;
    if first != "HIERARCHY" {
        return Err(err(l, format!("expected HIERARCHY, found '{first}'")));
    }
    let mut joints: Vec<Joint> = Vec::new();
    let mut channels = 0usize;
    // The hierarchy: ROOT blocks until MOTION.
    loop {
        let (l, t) = toks.next().ok_or_else(|| err(toks.line, "ends before MOTION".into()))?;
        match t {
            "ROOT" => parse_joint(&mut toks, &mut joints, &mut channels, None, l, path)?,
            "MOTION" => break,
            _ => return Err(err(l, format!("expected ROOT or MOTION, found '{t}'"))),
        }
    }
    if joints.is_empty() {
        return Err(err(toks.line, "no ROOT before MOTION".into()));
    }
    // "Frames: N" and "Frame Time: T" (a value may sit apart from its colon).
    let (l, t) = toks.next().ok_or_else(|| err(toks.line, "ends after MOTION: expected 'Frames:'".into()))?;
    let frames_tok = match t {
        "Frames:" => toks.next().map(|x| x.1),
        _ => match t.strip_prefix("Frames:") {
            Some(v) if !v.is_empty() => Some(v),
            _ => return Err(err(l, format!("expected 'Frames:', found '{t}'"))),
        },
    };
    let frames: usize = frames_tok
        .and_then(|v| v.parse().ok())
        .ok_or_else(|| err(l, format!("'Frames:' needs a whole number, found '{}'", frames_tok.unwrap_or(""))))?;
    if frames == 0 {
        return Err(err(l, "Frames: 0 (no motion)".into()));
    }
    let (l, t) = toks.next().ok_or_else(|| err(toks.line, "ends before 'Frame Time:'".into()))?;
    let (l2, t2) = toks.next().ok_or_else(|| err(l, "ends inside 'Frame Time:'".into()))?;
    if t != "Frame" || !t2.starts_with("Time:") {
        return Err(err(l, format!("expected 'Frame Time:', found '{t} {t2}'")));
    }
    let ft_tok = match t2.strip_prefix("Time:") {
        Some(v) if !v.is_empty() => v,
        _ => toks.next().ok_or_else(|| err(l2, "'Frame Time:' has no value".into()))?.1,
    };
    let frame_time: f64 = ft_tok.parse().map_err(|_| err(l2, format!("frame time '{ft_tok}' is not a number")))?;
    if !(frame_time.is_finite() && frame_time > 0.0) {
        return Err(err(l2, format!("frame time {ft_tok} must be positive")));
    }
    // Frame lines: the rest of the file, one frame per non-empty line.
    let data_from = toks.line + 1;
    let mut values = vec![0f32; frames * channels];
    let mut got = 0usize;
    for (i, line) in text.lines().enumerate().skip(data_from - 1) {
        let n = i + 1;
        if line.trim().is_empty() {
            continue;
        }
        if got == frames {
            return Err(err(n, format!("more frame lines than 'Frames: {frames}'")));
        }
        let row = &mut values[got * channels..(got + 1) * channels];
        let mut k = 0;
        for v in line.split_whitespace() {
            if k == channels {
                let c = line.split_whitespace().count();
                return Err(err(n, format!("frame {got} has {c} values; the hierarchy has {channels} channels")));
            }
            let x: f32 = v.parse().map_err(|_| err(n, format!("'{v}' is not a number (frame {got}, channel {k})")))?;
            if !x.is_finite() {
                return Err(err(n, format!("'{v}' is not finite (frame {got}, channel {k})")));
            }
            row[k] = x;
            k += 1;
        }
        if k != channels {
            return Err(err(n, format!("frame {got} has {k} values; the hierarchy has {channels} channels")));
        }
        got += 1;
    }
    if got < frames {
        let last = text.lines().count();
        return Err(err(last, format!("truncated: 'Frames: {frames}' but {got} frame lines")));
    }
    build(path, joints, channels, &values, frames, frame_time as f32, scale)
}

/// Whitespace tokens with their line numbers (1-based). `line` is the line of the last token.
struct Tokens<'a> {
    lines: std::iter::Enumerate<std::str::Lines<'a>>,
    current: std::str::SplitWhitespace<'a>,
    /// The rest of the current line after the last token (for names with spaces).
    rest: &'a str,
    line: usize,
}

impl<'a> Tokens<'a> {
    fn new(text: &'a str) -> Self {
        Tokens { lines: text.lines().enumerate(), current: "".split_whitespace(), rest: "", line: 0 }
    }
    fn next(&mut self) -> Option<(usize, &'a str)> {
        loop {
            if let Some(t) = self.current.next() {
                // Where this token ends within its line, for `rest_of_line`.
                let end = t.as_ptr() as usize + t.len() - self.rest.as_ptr() as usize;
                self.rest = &self.rest[end..];
                return Some((self.line, t));
            }
            let (i, l) = self.lines.next()?;
            self.line = i + 1;
            self.rest = l;
            self.current = l.split_whitespace();
        }
    }
    /// The rest of the current line, trimmed, consumed.
    fn rest_of_line(&mut self) -> &'a str {
        let r = self.rest.trim();
        self.current = "".split_whitespace();
        self.rest = "";
        r
    }
}

/// One `ROOT`/`JOINT` block, its keyword already read on line `at`.
fn parse_joint(
    toks: &mut Tokens,
    joints: &mut Vec<Joint>,
    channels: &mut usize,
    parent: Option<usize>,
    at: usize,
    path: &Path,
) -> Result<()> {
    let err = |line: usize, msg: String| AssetError::invalid(path, format!("line {line}: {msg}"));
    let mut name = toks.rest_of_line().to_string();
    let mut open = false;
    if let Some(n) = name.strip_suffix('{') {
        name = n.trim_end().to_string();
        open = true;
    }
    if name.is_empty() {
        return Err(err(at, "a joint without a name".into()));
    }
    if joints.len() >= MAX_NODES {
        return Err(err(at, format!("more than {MAX_NODES} joints and end sites (the node limit)")));
    }
    if !open {
        expect_open(toks, &format!("'{name}'"), path)?;
    }
    let me = joints.len();
    joints.push(Joint { name: name.clone(), parent, offset: Vec3::ZERO, channels: Vec::new(), first: *channels });
    let (mut has_offset, mut has_channels) = (false, false);
    loop {
        let (l, t) = toks
            .next()
            .ok_or_else(|| err(toks.line, format!("ends inside '{name}' (opened line {at}): missing '}}'")))?;
        match t {
            "OFFSET" => {
                joints[me].offset = read_vec3(toks, l, path)?;
                has_offset = true;
            }
            "CHANNELS" => {
                if has_channels {
                    return Err(err(l, format!("'{name}' has two CHANNELS lines")));
                }
                has_channels = true;
                let (l, n) = toks.next().ok_or_else(|| err(l, "CHANNELS without a count".into()))?;
                let n: usize = n.parse().map_err(|_| err(l, format!("CHANNELS count '{n}' is not a whole number")))?;
                if n > 6 {
                    return Err(err(l, format!("CHANNELS {n}: at most 6 (three positions, three rotations)")));
                }
                let mut list = Vec::with_capacity(n);
                for _ in 0..n {
                    let (cl, c) = toks.next().ok_or_else(|| err(l, format!("CHANNELS {n} lists fewer names")))?;
                    if cl != l {
                        return Err(err(l, format!("CHANNELS {n} lists fewer names on its line")));
                    }
                    let ch = channel(c).ok_or_else(|| err(l, format!("unknown channel '{c}'")))?;
                    if list.contains(&ch) {
                        return Err(err(l, format!("channel '{c}' listed twice")));
                    }
                    list.push(ch);
                }
                if !toks.rest_of_line().is_empty() {
                    return Err(err(l, format!("CHANNELS {n} lists more names than its count")));
                }
                joints[me].first = *channels;
                *channels += n;
                joints[me].channels = list;
            }
            "JOINT" => parse_joint(toks, joints, channels, Some(me), l, path)?,
            "End" => {
                let (sl, site) = toks.next().ok_or_else(|| err(l, "'End' without 'Site'".into()))?;
                let (site, open) = match site.strip_suffix('{') {
                    Some(s) => (s, true),
                    None => (site, false),
                };
                if site != "Site" || sl != l {
                    return Err(err(l, format!("expected 'End Site', found 'End {site}'")));
                }
                let open = open || toks.rest_of_line() == "{";
                parse_end_site(toks, joints, me, l, open, path)?;
            }
            "}" => break,
            "MOTION" => return Err(err(l, format!("MOTION before the '}}' that closes '{name}' (opened line {at})"))),
            _ => return Err(err(l, format!("unexpected '{t}' in '{name}'"))),
        }
    }
    if !has_offset {
        return Err(err(at, format!("'{name}' has no OFFSET")));
    }
    Ok(())
}

fn parse_end_site(
    toks: &mut Tokens,
    joints: &mut Vec<Joint>,
    parent: usize,
    at: usize,
    open: bool,
    path: &Path,
) -> Result<()> {
    let err = |line: usize, msg: String| AssetError::invalid(path, format!("line {line}: {msg}"));
    if !open {
        expect_open(toks, "End Site", path)?;
    }
    if joints.len() >= MAX_NODES {
        return Err(err(at, format!("more than {MAX_NODES} joints and end sites (the node limit)")));
    }
    let name = format!("{}_End", joints[parent].name);
    let me = joints.len();
    joints.push(Joint { name, parent: Some(parent), offset: Vec3::ZERO, channels: Vec::new(), first: 0 });
    let mut has_offset = false;
    loop {
        let (l, t) = toks
            .next()
            .ok_or_else(|| err(toks.line, format!("ends inside End Site (opened line {at}): missing '}}'")))?;
        match t {
            "OFFSET" => {
                joints[me].offset = read_vec3(toks, l, path)?;
                has_offset = true;
            }
            "}" => break,
            "JOINT" | "End" | "ROOT" => {
                return Err(err(l, format!("End Site (line {at}) has children: an end site ends a chain")))
            }
            "CHANNELS" => return Err(err(l, format!("End Site (line {at}) has CHANNELS: an end site has none"))),
            _ => return Err(err(l, format!("unexpected '{t}' in End Site (line {at})"))),
        }
    }
    if !has_offset {
        return Err(err(at, "End Site has no OFFSET".into()));
    }
    Ok(())
}

fn expect_open(toks: &mut Tokens, what: &str, path: &Path) -> Result<()> {
    let line = toks.line;
    match toks.next() {
        Some((_, "{")) => Ok(()),
        Some((l, t)) => Err(AssetError::invalid(path, format!("line {l}: expected '{{' after {what}, found '{t}'"))),
        None => Err(AssetError::invalid(path, format!("line {line}: ends after {what}: expected '{{'"))),
    }
}

fn read_vec3(toks: &mut Tokens, at: usize, path: &Path) -> Result<Vec3> {
    let mut v = [0f32; 3];
    for x in &mut v {
        let (l, t) =
            toks.next().ok_or_else(|| AssetError::invalid(path, format!("line {at}: OFFSET needs three numbers")))?;
        let f: f32 =
            t.parse().ok().filter(|f: &f32| f.is_finite() && l == at).ok_or_else(|| {
                AssetError::invalid(path, format!("line {at}: OFFSET needs three numbers, found '{t}'"))
            })?;
        *x = f;
    }
    Ok(Vec3::from(v))
}

fn channel(name: &str) -> Option<Chan> {
    let n = name.to_ascii_lowercase();
    let axis = match n.as_bytes().first()? {
        b'x' => 0,
        b'y' => 1,
        b'z' => 2,
        _ => return None,
    };
    match &n[1..] {
        "position" => Some(Chan::Pos(axis)),
        "rotation" => Some(Chan::Rot(axis)),
        _ => None,
    }
}

/// One joint's local rotation from its rotation channels' values, in the listed order.
fn euler(channels: &[Chan], row: &[f32]) -> Quat {
    let mut q = Quat::IDENTITY;
    for (c, &v) in channels.iter().zip(row) {
        if let Chan::Rot(a) = *c {
            let axis = [Vec3::X, Vec3::Y, Vec3::Z][a];
            q *= Quat::from_axis_angle(axis, v.to_radians());
        }
    }
    q
}

fn build(
    path: &Path,
    joints: Vec<Joint>,
    channels: usize,
    values: &[f32],
    frames: usize,
    frame_time: f32,
    scale: Option<f32>,
) -> Result<Model> {
    // The rest skeleton's vertical extent, in file units, picks the unit.
    let mut rest_pos = vec![Vec3::ZERO; joints.len()];
    for (i, j) in joints.iter().enumerate() {
        rest_pos[i] = j.parent.map_or(Vec3::ZERO, |p| rest_pos[p]) + j.offset;
    }
    let lo = rest_pos.iter().fold(f32::INFINITY, |a, p| a.min(p.y));
    let hi = rest_pos.iter().fold(f32::NEG_INFINITY, |a, p| a.max(p.y));
    let height = hi - lo;
    let (scale, note) = match scale {
        Some(s) => (s, format!("units: {s} m per file unit (--bvh-scale); skeleton height {:.3} m", height * s)),
        None => {
            let u = detect_unit(height).ok_or_else(|| {
                AssetError::invalid(
                    path,
                    "the rest skeleton has no height, so its units cannot be detected: give --bvh-scale",
                )
            })?;
            let note = format!(
                "units: {} ({:.5} m), detected from the skeleton height {height:.3} file units = {:.3} m; --bvh-scale overrides",
                u.name,
                u.metres,
                height * u.metres
            );
            (u.metres, note)
        }
    };
    let nodes: Vec<SkelNode> = joints
        .iter()
        .enumerate()
        .map(|(i, j)| SkelNode {
            name: j.name.clone(),
            source_node: i,
            parent: j.parent.map(|p| p as u32),
            rest: Transform { translation: j.offset * scale, ..Transform::IDENTITY },
        })
        .collect();
    let times: Vec<f32> = (0..frames).map(|f| f as f32 * frame_time).collect();
    let mut clip_channels = Vec::new();
    for (i, j) in joints.iter().enumerate() {
        let row = |f: usize| &values[f * channels + j.first..f * channels + j.first + j.channels.len()];
        if j.channels.iter().any(|c| matches!(c, Chan::Pos(_))) {
            let v = (0..frames)
                .map(|f| {
                    let mut p = j.offset;
                    for (c, &x) in j.channels.iter().zip(row(f)) {
                        if let Chan::Pos(a) = *c {
                            p[a] += x;
                        }
                    }
                    (p * scale).extend(0.0)
                })
                .collect();
            clip_channels.push(channel_of(i, ChannelPath::Translation, &times, v));
        }
        if j.channels.iter().any(|c| matches!(c, Chan::Rot(_))) {
            let mut prev = Quat::IDENTITY;
            let v = (0..frames)
                .map(|f| {
                    let mut q = euler(&j.channels, row(f)).normalize();
                    if q.dot(prev) < 0.0 {
                        q = -q;
                    }
                    prev = q;
                    Vec4::from(q)
                })
                .collect();
            clip_channels.push(channel_of(i, ChannelPath::Rotation, &times, v));
        }
    }
    let name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "bvh".into());
    let clip =
        Clip { name: Some(name), duration: times[frames - 1], channels: clip_channels, morph_weights: Vec::new() };
    // Every node a joint of one skin, bound at the rest pose.
    let mut global = vec![Mat4::IDENTITY; nodes.len()];
    for (i, n) in nodes.iter().enumerate() {
        global[i] = n.parent.map_or(Mat4::IDENTITY, |p| global[p as usize]) * n.rest.to_mat4();
    }
    let skin = Skin {
        name: "bvh".into(),
        joints: (0..nodes.len() as u32).collect(),
        inverse_bind: global.iter().map(|g| g.inverse()).collect(),
    };
    let palette = (0..nodes.len() as u32).map(|j| PaletteEntry::Joint { skin: 0, joint: j }).collect();
    let skeleton = Skeleton { nodes, skins: vec![skin], palette };
    let mut model = Model::new(
        path.display().to_string(),
        skeleton,
        vec![clip],
        Vec::new(),
        vec![Material::default()],
        Vec::new(),
        Vec::new(),
    );
    model.notes.push(note);
    model.validate()?;
    Ok(model)
}

fn channel_of(node: usize, path: ChannelPath, times: &[f32], values: Vec<Vec4>) -> Channel {
    Channel { node: node as u32, path, interpolation: Interpolation::Linear, times: times.to_vec(), values }
}

#[cfg(test)]
#[path = "bvh_tests.rs"]
mod tests;
