//! Scene files: TOML describing the terrain, the light, the camera and one or more crowds.
//!
//! Every table rejects unknown keys, every optional key has a default, and values are checked
//! after parsing. Errors are one line, `FILE:LINE[:COL]: KEY: what is wrong` (see
//! [`SceneError`]). Units: metres, seconds, degrees where a key says `_deg`; Y is up.

use crate::asset::builtin;
use crate::frame::SkinningMode;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// The scene shipped with the program (5,000 built-in humanoids on hilly terrain).
pub const DEFAULT_SCENE_TOML: &str = include_str!("../../scenes/default.toml");

/// Phase offset of the built-in run against the built-in walk. Both clips start at the left
/// heel strike, but the run's stance is 38 % of its cycle and the walk's 60 %; shifting the run
/// back by 0.14 cycles puts its stance inside the walk's (mid-stance alignment would be 0.89),
/// which a sweep of the foot-sliding measure over 1.4 to 3.0 m/s found best (0.82 to 0.90).
pub const BUILTIN_RUN_PHASE: f32 = 0.86;

/// Name of the built-in character crowds use by default.
pub const BUILTIN_HUMANOID: &str = "builtin:humanoid";

/// A scene file, parsed and checked. Top-level keys.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Scene {
    /// Shown in reports; defaults to "" (the caller may use the file stem).
    pub name: String,
    /// Output image size in pixels, `[width, height]`, each 16 to 16384.
    pub resolution: [u32; 2],
    /// Frames the benchmark measures (at least 1).
    pub frames: u32,
    /// Frames simulated and rendered before measuring starts.
    pub warmup: u32,
    /// Seed of everything random in the scene (crowds without their own seed derive theirs).
    pub seed: u64,
    /// Simulation step in seconds per frame (default 1/60).
    pub time_step: f32,
    /// `[camera]`.
    pub camera: CameraDesc,
    /// `[light]`.
    pub light: LightDesc,
    /// `[terrain]`.
    pub terrain: TerrainDesc,
    /// `[lod]`.
    pub lod: LodDesc,
    /// `[[crowd]]`, one or more.
    #[serde(rename = "crowd")]
    pub crowds: Vec<CrowdDesc>,
}

impl Scene {
    /// Seed of crowd `i`: its own `seed`, else the scene's seed plus `i`.
    pub fn crowd_seed(&self, i: usize) -> u64 {
        self.crowds[i].seed.unwrap_or(self.seed.wrapping_add(i as u64))
    }
}

impl Default for Scene {
    fn default() -> Self {
        Scene {
            name: String::new(),
            resolution: [1280, 720],
            frames: 300,
            warmup: 30,
            seed: 1,
            time_step: 1.0 / 60.0,
            camera: CameraDesc::default(),
            light: LightDesc::default(),
            terrain: TerrainDesc::default(),
            lod: LodDesc::default(),
            crowds: Vec::new(),
        }
    }
}

/// `[camera]`: a perspective camera, placed by hand or framing the crowd.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct CameraDesc {
    /// `true`: ignore `eye`/`target` and frame all crowds' start positions (see [`auto_frame`]).
    pub auto: bool,
    /// Camera position, world space (m).
    pub eye: [f32; 3],
    /// Point looked at, world space (m).
    pub target: [f32; 3],
    /// Vertical field of view in degrees (1 to 170).
    pub fov_y_deg: f32,
}

impl Default for CameraDesc {
    fn default() -> Self {
        CameraDesc { auto: true, eye: [0.0, 30.0, -60.0], target: [0.0, 0.0, 0.0], fov_y_deg: 50.0 }
    }
}

/// `[light]`: one directional light plus ambient.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct LightDesc {
    /// Direction towards the light, world space (need not be unit; not zero).
    pub direction: [f32; 3],
    /// Linear RGB colour, each component >= 0.
    pub color: [f32; 3],
    /// Multiplier of `color` (>= 0).
    pub intensity: f32,
    /// Ambient light, linear RGB, each >= 0.
    pub ambient: [f32; 3],
}

impl Default for LightDesc {
    fn default() -> Self {
        LightDesc { direction: [0.4, 1.0, 0.3], color: [1.0, 0.96, 0.9], intensity: 1.0, ambient: [0.18, 0.2, 0.24] }
    }
}

/// `[lod]`: GPU culling and levels of detail (the cull_lod pass).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct LodDesc {
    /// Frustum culling and LOD selection on (false: every instance at LOD0).
    pub enabled: bool,
    /// Largest screen-space simplification error in pixels: a coarser LOD is used once its
    /// meshoptimizer error projects to at most this many pixels (> 0).
    pub error_px: f32,
    /// Animation LOD: instances at LOD0..LOD3 resample their clips every this many frames,
    /// staggered (each 1 to 16; 1 = every frame).
    pub animation_every: [u32; 4],
}

impl Default for LodDesc {
    fn default() -> Self {
        LodDesc { enabled: true, error_px: 1.0, animation_every: [1, 1, 2, 4] }
    }
}

/// `[terrain]`: a square height field of hills centred on the origin.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct TerrainDesc {
    /// Side length in metres (x and z from -size/2 to size/2).
    pub size: f32,
    /// Grid cells per side of the rendered mesh (1 to 4096).
    pub resolution: u32,
    /// Amplitude of the hills in metres (0: flat).
    pub height: f32,
    /// Feature scale of the largest hills in metres (> 0).
    pub hills: f32,
    /// Seed of the noise.
    pub seed: u64,
}

impl Default for TerrainDesc {
    fn default() -> Self {
        TerrainDesc { size: 200.0, resolution: 128, height: 4.0, hills: 60.0, seed: 1 }
    }
}

/// How a crowd's agents are placed at the start.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum Placement {
    /// A square grid, `spacing` apart, with a little jitter.
    Grid,
    /// An even spiral filling a disc of `radius`.
    Disc,
    /// Uniformly random in a disc of `radius`.
    Random,
}

/// What a crowd's agents do.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum Behaviour {
    /// Walk with smoothly changing headings; stop and idle now and then.
    Wander,
    /// Walk to random goals on the terrain; idle a moment at each.
    Goals,
    /// Stand and idle.
    Idle,
}

/// One clip of a crowd's blend space: `{ name = "walk", speed = 1.4, phase = 0.0 }`.
#[derive(Clone, Debug, Deserialize, PartialEq, Default)]
#[serde(deny_unknown_fields, default)]
pub struct ClipDesc {
    /// Clip name in the model (or `#N`, its index). Built-in: defaults to the role's name.
    pub name: String,
    /// Speed in m/s (world, after `scale`) at which the clip's feet do not slide. Idle: 0.
    /// Built-in: defaults to the clip's documented speed times `scale`.
    pub speed: Option<f32>,
    /// Normalised phase (0 to 1) of this clip's cycle at the crowd's phase 0, to line up
    /// walk and run foot contacts. Default 0; built-in run: [`BUILTIN_RUN_PHASE`].
    pub phase: Option<f32>,
}

/// `clips`: the clips the blend space uses for each role.
#[derive(Clone, Debug, Deserialize, PartialEq, Default)]
#[serde(deny_unknown_fields, default)]
pub struct ClipsDesc {
    /// Standing clip (speed 0).
    pub idle: ClipDesc,
    /// Walking clip.
    pub walk: ClipDesc,
    /// Running clip; optional for glTF characters (an empty name: none).
    pub run: ClipDesc,
}

/// `[[crowd]]`: a group of agents sharing a character and a behaviour.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct CrowdDesc {
    /// `builtin:humanoid`, or a `.glb`/`.gltf` path relative to the scene file's folder;
    /// after loading, the resolved path.
    pub character: String,
    /// Number of agents (1 to 1,000,000).
    pub count: u32,
    /// `grid`, `disc` or `random`.
    pub placement: Placement,
    /// Grid spacing in metres (grid), also the density used for the default `radius`.
    pub spacing: f32,
    /// Disc radius in metres (disc, random); default: enough for `count` at `spacing`.
    pub radius: Option<f32>,
    /// Centre of the placement, `[x, z]` in metres.
    pub centre: [f32; 2],
    /// Seed of this crowd; default: the scene seed plus the crowd's index.
    pub seed: Option<u64>,
    /// Uniform scale of the character (e.g. 0.01 for a model authored in centimetres).
    pub scale: f32,
    /// Cruising speed range `[min, max]` in m/s; each agent draws its own.
    pub speed: [f32; 2],
    /// `wander`, `goals` or `idle`.
    pub behaviour: Behaviour,
    /// Clips per role (idle, walk, run) and their reference speeds.
    pub clips: ClipsDesc,
    /// Seconds an idle <-> locomotion transition blends over (> 0).
    pub crossfade: f32,
    /// Largest change of speed in m/s per second (> 0).
    pub acceleration: f32,
    /// Largest turning rate in degrees per second (> 0).
    pub turn_rate_deg: f32,
    /// Radius in metres within which agents steer away from each other (> 0).
    pub personal_space: f32,
    /// Seconds of walking between stops, `[min, max]` (wander and goals).
    pub walk_time: [f32; 2],
    /// Seconds a stop lasts, `[min, max]`.
    pub stop_time: [f32; 2],
    /// Joints whose ground contact the foot-sliding measurement watches. Built-in: the toes.
    pub feet: Vec<String>,
    /// `lbs`, `dqs` (dual quaternions) or `explicit` (baked vertex animation at every LOD).
    pub skinning: SkinningMode,
    /// Hybrid crowds: instances at this LOD (0 to 3) and coarser play the baked vertex
    /// animation, nearer ones are skinned with `skinning` (lbs or dqs).
    pub explicit_from_lod: Option<u32>,
    /// Samples per second of the bake explicit instances play (1 to 240).
    pub vertex_anim_fps: f32,
    /// Bits per baked position component: 16 (relative to each clip's box) or 32 (float).
    pub vertex_anim_bits: u32,
}

impl CrowdDesc {
    /// The first LOD that plays baked vertex animation, if any.
    pub fn explicit_from(&self) -> Option<u32> {
        match self.skinning {
            SkinningMode::Explicit => Some(0),
            _ => self.explicit_from_lod,
        }
    }
}

impl Default for CrowdDesc {
    fn default() -> Self {
        CrowdDesc {
            character: String::new(),
            count: 100,
            placement: Placement::Grid,
            spacing: 2.0,
            radius: None,
            centre: [0.0, 0.0],
            seed: None,
            scale: 1.0,
            speed: [1.0, 1.8],
            behaviour: Behaviour::Wander,
            clips: ClipsDesc::default(),
            crossfade: 0.25,
            acceleration: 4.0,
            turn_rate_deg: 40.0,
            personal_space: 0.9,
            walk_time: [6.0, 20.0],
            stop_time: [1.5, 5.0],
            feet: Vec::new(),
            skinning: SkinningMode::Lbs,
            explicit_from_lod: None,
            vertex_anim_fps: 30.0,
            vertex_anim_bits: 16,
        }
    }
}

/// A role's clip after defaults: name, speed (m/s, world) and phase offset.
#[derive(Clone, Debug, PartialEq)]
pub struct ClipRole {
    pub name: String,
    pub speed: f32,
    pub phase: f32,
}

impl CrowdDesc {
    /// `true` for the built-in humanoid.
    pub fn is_builtin(&self) -> bool {
        self.character.starts_with("builtin:")
    }

    /// Idle, walk and (if any) run, in increasing speed, defaults applied.
    pub fn roles(&self) -> Vec<ClipRole> {
        let c = &self.clips;
        let mut v = vec![role(&c.idle, 0.0), role(&c.walk, 0.0)];
        if !c.run.name.is_empty() {
            v.push(role(&c.run, 0.0));
        }
        v
    }

    /// Radius of the disc the agents start in (m).
    pub fn placement_radius(&self) -> f32 {
        self.radius.unwrap_or_else(|| self.spacing * (self.count as f32 / std::f32::consts::PI).sqrt() * 1.05)
    }

    /// Half the side (grid) or the radius (disc, random) of the start area (m).
    pub fn placement_half_extent(&self) -> f32 {
        match self.placement {
            Placement::Grid => {
                let side = (self.count as f32).sqrt().ceil();
                0.5 * (side - 1.0).max(0.0) * self.spacing
            }
            _ => self.placement_radius(),
        }
    }
}

fn role(c: &ClipDesc, default_speed: f32) -> ClipRole {
    ClipRole { name: c.name.clone(), speed: c.speed.unwrap_or(default_speed), phase: c.phase.unwrap_or(0.0) }
}

/// A scene error, displayed as one line: `FILE:LINE[:COL]: MESSAGE`.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    #[error("{}:{line}{}: {msg}", path.display(), col.map(|c| format!(":{c}")).unwrap_or_default())]
    At { path: PathBuf, line: usize, col: Option<usize>, msg: String },
    #[error("{}: cannot read: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

/// Read and check a scene file.
pub fn load(path: &Path) -> Result<Scene, SceneError> {
    let text = std::fs::read_to_string(path).map_err(|source| SceneError::Io { path: path.to_path_buf(), source })?;
    parse(&text, path)
}

/// Parse and check scene text; `path` names the file in errors and is the base of relative
/// character paths.
pub fn parse(text: &str, path: &Path) -> Result<Scene, SceneError> {
    let mut scene: Scene = toml::from_str(text).map_err(|e| syntax_error(text, path, &e))?;
    let base = path.parent().unwrap_or(Path::new(""));
    validate(&mut scene, base).map_err(|(table, key, msg)| {
        let (line, key) = locate(text, &table, &key);
        SceneError::At { path: path.to_path_buf(), line, col: None, msg: format!("{key}: {msg}") }
    })?;
    Ok(scene)
}

/// The shipped default scene (its character is built in, so no file is read).
pub fn default_scene() -> Scene {
    parse(DEFAULT_SCENE_TOML, Path::new("scenes/default.toml")).expect("the shipped default scene is valid")
}

/// Where the camera goes for `auto = true`: (eye, target) seeing a square of half-side
/// `half` (m) centred on `centre` (world), from the south-west and above, at `fov_y_deg`.
pub fn auto_frame(centre: [f32; 3], half: f32, fov_y_deg: f32) -> ([f32; 3], [f32; 3]) {
    let fov = fov_y_deg.to_radians().clamp(0.1, 3.0);
    let dist = (half * 1.2 / (0.5 * fov).tan()).max(3.0);
    let dir = glam::Vec3::new(-0.45, 0.55, -0.7).normalize();
    let eye = glam::Vec3::from(centre) + dir * dist;
    (eye.to_array(), centre)
}

// ---------------------------------------------------------------------------------------------
// Errors with positions.
// ---------------------------------------------------------------------------------------------

/// 1-based (line, column) of a byte offset.
fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(text.len());
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

/// The `[table]` or `[[table]]` header in force at `offset`, as written (e.g. `[[crowd]]`).
fn header_at(text: &str, offset: usize) -> Option<String> {
    let offset = offset.min(text.len());
    text[..offset]
        .lines()
        .map(str::trim)
        .rfind(|l| l.starts_with('['))
        .map(|l| l.split('#').next().unwrap_or(l).trim().to_string())
}

/// The table path of a header: `[[crowd]]` -> `crowd`, `[crowd.clips]` -> `crowd.clips`.
fn header_path(h: &str) -> String {
    h.trim_matches(|c| c == '[' || c == ']').trim().to_string()
}

/// The key on the line holding `offset` (the text before `=`), if any.
fn key_at(text: &str, offset: usize) -> Option<String> {
    let offset = offset.min(text.len());
    let start = text[..offset].rfind('\n').map_or(0, |i| i + 1);
    let line = text[start..].lines().next().unwrap_or("");
    let (k, _) = line.split_once('=')?;
    let k = k.trim();
    (!k.is_empty() && !k.starts_with('[')).then(|| k.trim_matches('"').to_string())
}

/// Turn toml/serde's error into ours: position from the span, key from the text there.
fn syntax_error(text: &str, path: &Path, e: &toml::de::Error) -> SceneError {
    let offset = e.span().map_or(0, |s| s.start);
    let (line, col) = line_col(text, offset);
    let raw = e.message().trim().replace('\n', " ");
    let header = header_at(text, offset);
    let msg = if let Some(rest) = raw.strip_prefix("unknown field `") {
        let name = rest.split('`').next().unwrap_or(rest);
        let table = header.unwrap_or_else(|| "the top level".into());
        format!("unknown key '{name}' in {table}")
    } else if let Some(key) = key_at(text, offset) {
        let table = header.map(|h| header_path(&h) + ".").unwrap_or_default();
        format!("{table}{key}: {raw}")
    } else {
        raw
    };
    SceneError::At { path: path.to_path_buf(), line, col: Some(col), msg }
}

/// Which table a validation error is about.
#[derive(Clone, Debug, PartialEq)]
enum Table {
    Top,
    Named(&'static str),
    Crowd(usize),
}

type Invalid = (Table, String, String);

/// The line of `key` (dotted path inside `table`) in the text, and the key as shown
/// (`crowd.count`). Falls back to the table's header line, then line 1.
fn locate(text: &str, table: &Table, key: &str) -> (usize, String) {
    let (_, section) = section(text, table);
    let shown = match table {
        Table::Top => key.to_string(),
        Table::Named(t) => format!("{t}.{key}"),
        Table::Crowd(_) => format!("crowd.{key}"),
    };
    let Some((start, end)) = section else {
        return (1, shown);
    };
    let mut at = start;
    for part in key.split('.') {
        match find_key(&text[at..end], part) {
            Some(i) => at += i,
            None => break,
        }
    }
    (line_col(text, at).0, shown)
}

/// Byte range of a table's section: from its header to the next header of another table.
/// Top level: up to the first header.
fn section(text: &str, table: &Table) -> (String, Option<(usize, usize)>) {
    let mut starts = Vec::new();
    let mut pos = 0;
    for line in text.split_inclusive('\n') {
        let t = line.trim();
        if t.starts_with('[') {
            starts.push((pos, header_path(t.split('#').next().unwrap_or(t).trim())));
        }
        pos += line.len();
    }
    let end_after = |s: usize, name: &str| {
        starts.iter().find(|(p, h)| *p > s && !(h.starts_with(name) && h != name)).map_or(text.len(), |(p, _)| *p)
    };
    match table {
        Table::Top => (String::new(), Some((0, starts.first().map_or(text.len(), |s| s.0)))),
        Table::Named(name) => {
            let s = starts.iter().find(|(_, h)| h == name).map(|s| s.0);
            (name.to_string(), s.map(|s| (s, end_after(s, name))))
        }
        Table::Crowd(i) => {
            let s = starts.iter().filter(|(_, h)| h == "crowd").nth(*i).map(|s| s.0);
            ("crowd".into(), s.map(|s| (s, end_after(s, "crowd"))))
        }
    }
}

/// Offset of `key` used as a key in `s` (followed by `=`, `.` or `]` after spaces).
fn find_key(s: &str, key: &str) -> Option<usize> {
    let bytes = s.as_bytes();
    let mut from = 0;
    while let Some(i) = s[from..].find(key).map(|i| i + from) {
        let before_ok = i == 0 || matches!(bytes[i - 1], b' ' | b'\t' | b'\n' | b'{' | b',' | b'.' | b'[');
        let after = s[i + key.len()..].trim_start_matches([' ', '\t']);
        let after_ok = after.starts_with('=') || after.starts_with('.') || after.starts_with(']');
        if before_ok && after_ok {
            return Some(i);
        }
        from = i + key.len();
    }
    None
}

// ---------------------------------------------------------------------------------------------
// Validation.
// ---------------------------------------------------------------------------------------------

fn bad(table: Table, key: &str, msg: impl Into<String>) -> Invalid {
    (table, key.to_string(), msg.into())
}

fn finite_all(v: &[f32]) -> bool {
    v.iter().all(|x| x.is_finite())
}

fn validate(scene: &mut Scene, base: &Path) -> Result<(), Invalid> {
    validate_top(scene)?;
    validate_camera(&scene.camera)?;
    validate_light(&scene.light)?;
    validate_terrain(&scene.terrain)?;
    validate_lod(&scene.lod)?;
    if scene.crowds.is_empty() {
        return Err(bad(Table::Top, "crowd", "at least one [[crowd]] is required"));
    }
    let half = 0.5 * scene.terrain.size;
    for (i, c) in scene.crowds.iter_mut().enumerate() {
        validate_crowd(c, Table::Crowd(i), base, half)?;
    }
    Ok(())
}

fn validate_top(s: &Scene) -> Result<(), Invalid> {
    if s.resolution.iter().any(|r| !(16..=16384).contains(r)) {
        return Err(bad(Table::Top, "resolution", "each side must be 16 to 16384"));
    }
    if s.frames < 1 {
        return Err(bad(Table::Top, "frames", "must be at least 1"));
    }
    if !(s.time_step.is_finite() && s.time_step > 0.0 && s.time_step <= 1.0) {
        return Err(bad(Table::Top, "time_step", "must be a number of seconds in (0, 1]"));
    }
    Ok(())
}

fn validate_camera(c: &CameraDesc) -> Result<(), Invalid> {
    let t = || Table::Named("camera");
    if !finite_all(&c.eye) || !finite_all(&c.target) {
        return Err(bad(t(), "eye", "eye and target must be finite"));
    }
    if !c.auto && c.eye == c.target {
        return Err(bad(t(), "target", "must differ from eye"));
    }
    if !(c.fov_y_deg.is_finite() && (1.0..=170.0).contains(&c.fov_y_deg)) {
        return Err(bad(t(), "fov_y_deg", "must be 1 to 170 degrees"));
    }
    Ok(())
}

fn validate_light(l: &LightDesc) -> Result<(), Invalid> {
    let t = || Table::Named("light");
    if !finite_all(&l.direction) || l.direction.iter().all(|&d| d == 0.0) {
        return Err(bad(t(), "direction", "must be a finite, non-zero vector"));
    }
    for (key, v) in [("color", &l.color), ("ambient", &l.ambient)] {
        if !finite_all(v) || v.iter().any(|&x| x < 0.0) {
            return Err(bad(t(), key, "components must be finite and >= 0"));
        }
    }
    if !(l.intensity.is_finite() && l.intensity >= 0.0) {
        return Err(bad(t(), "intensity", "must be finite and >= 0"));
    }
    Ok(())
}

fn validate_lod(d: &LodDesc) -> Result<(), Invalid> {
    let t = || Table::Named("lod");
    if !(d.error_px.is_finite() && d.error_px > 0.0) {
        return Err(bad(t(), "error_px", "must be a number of pixels > 0"));
    }
    if d.animation_every.iter().any(|n| !(1..=16).contains(n)) {
        return Err(bad(t(), "animation_every", "each must be 1 to 16 frames"));
    }
    Ok(())
}

fn validate_terrain(d: &TerrainDesc) -> Result<(), Invalid> {
    let t = || Table::Named("terrain");
    if !(d.size.is_finite() && d.size >= 1.0 && d.size <= 100_000.0) {
        return Err(bad(t(), "size", "must be 1 to 100000 metres"));
    }
    if !(1..=4096).contains(&d.resolution) {
        return Err(bad(t(), "resolution", "must be 1 to 4096 cells per side"));
    }
    if !(d.height.is_finite() && d.height >= 0.0) {
        return Err(bad(t(), "height", "must be finite and >= 0 metres"));
    }
    if !(d.hills.is_finite() && d.hills > 0.0) {
        return Err(bad(t(), "hills", "must be finite and > 0 metres"));
    }
    Ok(())
}

fn check_range(t: &Table, key: &str, r: [f32; 2], what: &str) -> Result<(), Invalid> {
    if !finite_all(&r) || r[0] < 0.0 || r[1] < r[0] {
        return Err(bad(t.clone(), key, format!("must be [min, max] {what} with 0 <= min <= max")));
    }
    Ok(())
}

fn positive(t: &Table, key: &str, v: f32) -> Result<(), Invalid> {
    if !(v.is_finite() && v > 0.0) {
        return Err(bad(t.clone(), key, "must be a finite number > 0"));
    }
    Ok(())
}

fn validate_crowd(c: &mut CrowdDesc, t: Table, base: &Path, half: f32) -> Result<(), Invalid> {
    resolve_character(c, &t, base)?;
    if !(1..=1_000_000).contains(&c.count) {
        return Err(bad(t, "count", "must be at least 1 (and at most 1000000)"));
    }
    positive(&t, "spacing", c.spacing)?;
    positive(&t, "scale", c.scale)?;
    positive(&t, "crossfade", c.crossfade)?;
    positive(&t, "acceleration", c.acceleration)?;
    positive(&t, "turn_rate_deg", c.turn_rate_deg)?;
    positive(&t, "personal_space", c.personal_space)?;
    if let Some(r) = c.radius {
        positive(&t, "radius", r)?;
    }
    if !finite_all(&c.centre) {
        return Err(bad(t, "centre", "must be finite"));
    }
    check_range(&t, "speed", c.speed, "m/s")?;
    check_range(&t, "walk_time", c.walk_time, "seconds")?;
    check_range(&t, "stop_time", c.stop_time, "seconds")?;
    if c.walk_time[1] <= 0.0 {
        return Err(bad(t, "walk_time", "max must be > 0"));
    }
    match (c.skinning, c.explicit_from_lod) {
        (_, Some(l)) if l > 3 => return Err(bad(t, "explicit_from_lod", "must be a LOD from 0 to 3")),
        (SkinningMode::Explicit, Some(_)) => {
            let msg = "skinning = \"explicit\" already plays every LOD explicitly; for a hybrid crowd set skinning = \"lbs\" or \"dqs\" with explicit_from_lod";
            return Err(bad(t, "explicit_from_lod", msg));
        }
        _ => {}
    }
    if !(c.vertex_anim_fps.is_finite() && (1.0..=240.0).contains(&c.vertex_anim_fps)) {
        return Err(bad(t, "vertex_anim_fps", "must be 1 to 240 samples per second"));
    }
    if ![16, 32].contains(&c.vertex_anim_bits) {
        return Err(bad(t, "vertex_anim_bits", "must be 16 or 32"));
    }
    let reach = c.placement_half_extent() + c.centre[0].abs().max(c.centre[1].abs());
    if reach > half {
        let msg = format!("the start area reaches {reach:.1} m from the origin; terrain.size allows {half:.1} m");
        let key = if c.placement == Placement::Grid { "spacing" } else { "radius" };
        return Err(bad(t, key, msg));
    }
    validate_clips(c, &t)
}

/// Builtin names stay as they are; paths are made relative to the scene folder and must exist.
fn resolve_character(c: &mut CrowdDesc, t: &Table, base: &Path) -> Result<(), Invalid> {
    if c.character.is_empty() {
        return Err(bad(t.clone(), "character", format!("required ('{BUILTIN_HUMANOID}' or a .glb/.gltf path)")));
    }
    if let Some(name) = c.character.strip_prefix("builtin:") {
        if !builtin::NAMES.contains(&name) {
            let known = builtin::NAMES.join(", ");
            return Err(bad(t.clone(), "character", format!("unknown built-in '{name}' (known: {known})")));
        }
        return Ok(());
    }
    let p = base.join(&c.character);
    if !p.is_file() {
        return Err(bad(t.clone(), "character", format!("no such file: {}", p.display())));
    }
    c.character = p.to_string_lossy().into_owned();
    Ok(())
}

fn validate_clips(c: &mut CrowdDesc, t: &Table) -> Result<(), Invalid> {
    if c.is_builtin() {
        fill_builtin(&mut c.clips.idle, "idle", 0.0, 0.0);
        fill_builtin(&mut c.clips.walk, "walk", builtin::WALK_SPEED_MPS * c.scale, 0.0);
        let (run_speed, run_phase) = (builtin::RUN_SPEED_MPS * c.scale, BUILTIN_RUN_PHASE);
        fill_builtin(&mut c.clips.run, "run", run_speed, run_phase);
        if c.feet.is_empty() {
            c.feet = vec!["toe.L".into(), "toe.R".into()];
        }
    }
    let (idle, walk, run) = (&c.clips.idle, &c.clips.walk, &c.clips.run);
    for (role, d) in [("idle", idle), ("walk", walk)] {
        if d.name.is_empty() {
            return Err(bad(t.clone(), &format!("clips.{role}"), "a clip name is required for a glTF character"));
        }
    }
    for (role, d) in [("idle", idle), ("walk", walk), ("run", run)] {
        if d.phase.is_some_and(|p| !(p.is_finite() && (0.0..=1.0).contains(&p))) {
            return Err(bad(t.clone(), &format!("clips.{role}.phase"), "must be 0 to 1"));
        }
    }
    if idle.speed.is_some_and(|s| s != 0.0) {
        return Err(bad(t.clone(), "clips.idle.speed", "must be 0 (idle stands still)"));
    }
    let ws = walk.speed.unwrap_or(0.0);
    if !(ws.is_finite() && ws > 0.0) {
        return Err(bad(t.clone(), "clips.walk.speed", "required, a speed in m/s > 0"));
    }
    if !run.name.is_empty() {
        let rs = run.speed.unwrap_or(0.0);
        if !(rs.is_finite() && rs > ws) {
            return Err(bad(t.clone(), "clips.run.speed", "required, a speed in m/s above the walk's"));
        }
    }
    Ok(())
}

fn fill_builtin(d: &mut ClipDesc, name: &str, speed: f32, phase: f32) {
    if d.name.is_empty() && d.phase.is_none() {
        d.phase = Some(phase);
    }
    if d.name.is_empty() {
        d.name = name.into();
    }
    if d.speed.is_none() {
        d.speed = Some(speed);
    }
}

#[cfg(test)]
mod tests {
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
}
