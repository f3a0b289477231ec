//! Scene files: TOML describing the terrain, the light, the camera and one or more crowds.
//!
//! Every table rejects unknown keys, every optional key has a default, and values are checked
//! after parsing. Errors are one line, `FILE:LINE[:COL]: KEY: what is wrong` (see
//! [`SceneError`]). Units: metres, seconds, degrees where a key says `_deg`; Y is up.

use crate::asset::builtin;
use crate::frame::SkinningMode;
use serde::Deserialize;
use std::path::{Path, PathBuf};

#[path = "scene_positions.rs"]
mod positions;
#[cfg(test)]
#[path = "scene_tests.rs"]
mod tests;
#[path = "scene_validate.rs"]
mod validation;

pub use positions::shown_key;
use positions::{locate, syntax_error, Invalid, Table};
use validation::validate;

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
    /// The file it was read from (None: the embedded default), for errors found later.
    #[serde(skip)]
    pub source: Option<PathBuf>,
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
            source: None,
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
    /// Simulation LOD (crowd::sim_lod): agents off screen or shorter than `steer_far_px` on
    /// screen steer every this many frames, staggered, and coast between (1 to 16; 1 = off).
    pub steer_every: u32,
    /// A visible agent shorter than this many pixels counts as far for the simulation LOD.
    pub steer_far_px: f32,
    /// Far instances as animated impostors (passes::impostor), from an atlas baked on first
    /// use and cached; false: LOD3 meshes all the way out.
    pub impostors: bool,
    /// Projected radius in pixels (the LOD measure) at or below which an instance is an
    /// impostor; None: derived from the atlas (no magnification, within LOD3's band).
    pub impostor_px: Option<f32>,
}

impl Default for LodDesc {
    fn default() -> Self {
        let sim = crate::crowd::sim_lod::SimLod::default();
        LodDesc {
            enabled: true,
            error_px: 1.0,
            animation_every: [1, 1, 2, 4],
            steer_every: sim.every,
            steer_far_px: sim.far_px,
            impostors: true,
            impostor_px: None,
        }
    }
}

impl LodDesc {
    /// The simulation LOD settings.
    pub fn sim(&self) -> crate::crowd::sim_lod::SimLod {
        crate::crowd::sim_lod::SimLod { every: self.steer_every, far_px: self.steer_far_px }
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
    /// An even spread over a sector of a ring (a wedge with its tip cut off): tip at `centre`,
    /// opening `half_angle_deg` either side of `heading_deg`, from `inner_radius` to `radius`.
    /// A camera's view of the ground is close to one.
    Sector,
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
    /// Built-in: defaults to the clip's documented speed times `scale`. Missing or `"auto"`
    /// on a glTF or BVH character: measured from the motion when the scene loads (the rig's
    /// feet, else `feet`: retarget::locomotion).
    #[serde(deserialize_with = "speed_or_auto")]
    pub speed: Option<f32>,
    /// Normalised phase (0 to 1) of this clip's cycle at the crowd's phase 0, to line up
    /// walk and run foot contacts. Default 0; built-in run: [`BUILTIN_RUN_PHASE`].
    pub phase: Option<f32>,
    /// Take the clip from another humanoid's file (a `.bvh`, `.glb` or `.gltf`, relative to
    /// the scene file): it is retargeted onto the character when the scene loads
    /// (crate::retarget, with contact cleanup) and added to it as `<clip>@<file>`.
    pub file: Option<String>,
    /// With `file`: that file's clip (name or `#N`; default `#0`).
    pub clip: Option<String>,
}

/// A clip speed: a number (m/s) or `"auto"` (None: measured).
fn speed_or_auto<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<f32>, D::Error> {
    #[derive(Deserialize)]
    #[serde(untagged)]
    enum S {
        N(f64),
        W(String),
    }
    match S::deserialize(d)? {
        S::N(x) => Ok(Some(x as f32)),
        S::W(w) if w == "auto" => Ok(None),
        S::W(w) => Err(serde::de::Error::custom(format!("expected a speed in m/s or \"auto\", found \"{w}\""))),
    }
}

/// `clips`: the clips the blend space uses for each role.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ClipsDesc {
    /// Standing clip (speed 0).
    pub idle: ClipDesc,
    /// Walking clip.
    pub walk: ClipDesc,
    /// Running clip; optional for glTF characters (an empty name: none).
    pub run: ClipDesc,
    /// The part of the walk-to-run speed range, centred on its middle, over which the walk
    /// and the run blend (0 to 1; 1: the whole range). Below it the walk plays faster, above
    /// it the run slower. Gaits that do not blend (a walk and a gallop) want a narrow band.
    pub gait_blend: f32,
}

impl Default for ClipsDesc {
    fn default() -> Self {
        ClipsDesc { idle: ClipDesc::default(), walk: ClipDesc::default(), run: ClipDesc::default(), gait_blend: 1.0 }
    }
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
    /// `grid`, `disc`, `random` or `sector`.
    pub placement: Placement,
    /// Grid spacing in metres (grid), also the density used for the default `radius`.
    pub spacing: f32,
    /// Disc radius in metres (disc, random); default: enough for `count` at `spacing`.
    pub radius: Option<f32>,
    /// Centre of the placement, `[x, z]` in metres (sector: its tip).
    pub centre: [f32; 2],
    /// Sector: the direction it opens towards, degrees about +Y (0: +Z, 90: +X).
    pub heading_deg: f32,
    /// Sector: half its opening angle, degrees (0 to 180).
    pub half_angle_deg: f32,
    /// Sector: the inner radius (m) below `radius`; 0: a full wedge.
    pub inner_radius: f32,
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
    /// Empty on a glTF or BVH character: its feet (the rig's, else leaf joints near the
    /// ground), filled in when the scene loads.
    pub feet: Vec<String>,
    /// A rig override file (TOML `[bones]`, as `horde rig --rig`), relative to the scene file;
    /// after loading, the resolved path. Used by the crowd's foot IK, measured speeds and
    /// clips taken from other files.
    pub rig: Option<String>,
    /// Clips whose speed is measured get their feet planted at that speed on load
    /// (retarget::locomotion::plant_clip). `false`: measured, played as authored.
    pub plant_feet: bool,
    /// `lbs`, `dqs` (dual quaternions) or `explicit` (baked vertex animation at every LOD).
    pub skinning: SkinningMode,
    /// Hybrid crowds: instances at this LOD (0 to 3) and coarser play the baked vertex
    /// animation, nearer ones are skinned with `skinning` (lbs or dqs).
    pub explicit_from_lod: Option<u32>,
    /// Samples per second of the bake explicit instances play (1 to 240).
    pub vertex_anim_fps: f32,
    /// Bits per baked position component: 16 (relative to each clip's box) or 32 (float).
    pub vertex_anim_bits: u32,
    /// `[crowd.masks]`: layer masks of this crowd's character by joint names (added to the
    /// character's own; the built-in has `lower`, `upper`, `head` and `full`).
    pub masks: std::collections::BTreeMap<String, crate::asset::mask::MaskDef>,
    /// `[[crowd.actions]]`: masked actions agents play at random while they move or stand.
    pub actions: Vec<ActionDesc>,
    /// `[crowd.sockets]`: sockets added to the character (a joint and a local offset).
    pub sockets: std::collections::BTreeMap<String, SocketDesc>,
    /// `[[crowd.props]]`: props agents may carry, each with its chance (at most one prop per
    /// joint: props whose sockets hang on the same joint exclude each other).
    pub props: Vec<PropDesc>,
    /// Props are drawn at LODs below this one (0 to 4; 4: at every LOD).
    pub props_max_lod: u32,
    /// `[crowd.variety]`: colour palettes per texture region and a height range.
    pub variety: Option<VarietyDesc>,
    /// `[[crowd.talk]]`: agents near the camera speak lines (crowd::talk).
    pub talk: Vec<TalkDesc>,
    /// Lines of keys whose values are checked against the character when it is loaded
    /// (`masks.NAME`, `actions#K.clip`, `actions#K.mask`), for `file:line` errors then.
    #[serde(skip)]
    pub key_lines: std::collections::BTreeMap<String, usize>,
}

/// `[crowd.sockets]` entry: `{ joint = "hand.R", offset = [x, y, z], rotation_deg = [x, y, z] }`.
#[derive(Clone, Debug, Deserialize, PartialEq, Default)]
#[serde(deny_unknown_fields, default)]
pub struct SocketDesc {
    pub joint: String,
    /// Metres, in the joint's space.
    pub offset: [f32; 3],
    /// XYZ Euler angles in degrees, in the joint's space.
    pub rotation_deg: [f32; 3],
}

/// `[crowd.variety]`: per region a palette of `#rrggbb` sRGB colours each agent draws one
/// from (regions: the built-in's skin, shirt, trousers and hair), and a height scale range.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct VarietyDesc {
    pub skin: Vec<String>,
    pub shirt: Vec<String>,
    pub trousers: Vec<String>,
    pub hair: Vec<String>,
    /// Uniform scale per agent, `[min, max]`, within [0.5, 2].
    pub height: [f32; 2],
}

impl Default for VarietyDesc {
    fn default() -> Self {
        VarietyDesc { skin: Vec::new(), shirt: Vec::new(), trousers: Vec::new(), hair: Vec::new(), height: [1.0, 1.0] }
    }
}

impl VarietyDesc {
    /// The palettes in linear RGB, in crowd::variety::REGIONS order (checked at parse time).
    pub fn variety(&self) -> crate::crowd::variety::Variety {
        let conv = |v: &Vec<String>| v.iter().filter_map(|s| crate::crowd::variety::parse_hex(s)).collect();
        crate::crowd::variety::Variety {
            palettes: [conv(&self.skin), conv(&self.shirt), conv(&self.trousers), conv(&self.hair)],
            height: self.height,
        }
    }
}

/// `[[crowd.props]]`: a prop (`builtin:rifle`, or a .glb/.gltf path relative to the scene)
/// at a socket, carried by each agent with `probability`.
#[derive(Clone, Debug, Deserialize, PartialEq, Default)]
#[serde(deny_unknown_fields, default)]
pub struct PropDesc {
    pub prop: String,
    pub socket: String,
    pub probability: f32,
}

/// `[[crowd.talk]]`: the agents of the crowd within `within` metres of the camera speak, one
/// line after another with a pause between, and blink (crowd::talk). Lines are texts (timed
/// by espeak-ng when the scene loads), phoneme timing or Papagayo files, or prepared clips
/// (`horde lipsync --out X.json`); paths are relative to the scene file.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct TalkDesc {
    /// Metres from the camera within which agents talk (and look at the camera).
    pub within: f32,
    /// Texts to speak (espeak-ng).
    pub lines: Vec<String>,
    /// Phoneme timing files (`START END PHONEME`) or Papagayo/Moho `.dat` files.
    pub phonemes: Vec<String>,
    /// Prepared lip-sync clips (`horde-lipsync/1` JSON).
    pub clips: Vec<String>,
    /// Seconds of silence between an agent's lines, `[min, max]`.
    pub pause: [f32; 2],
    /// Mean seconds between blinks (0: no blinks).
    pub blink_every: f32,
    /// espeak-ng voice for `lines`.
    pub voice: String,
    /// The heads of talking agents turn towards the camera (IK look-at).
    pub look_at: bool,
}

impl Default for TalkDesc {
    fn default() -> Self {
        TalkDesc {
            within: 12.0,
            lines: Vec::new(),
            phonemes: Vec::new(),
            clips: Vec::new(),
            pause: [0.6, 2.0],
            blink_every: 4.0,
            voice: "en".into(),
            look_at: true,
        }
    }
}

/// `[[crowd.actions]]`: one action the crowd's agents can play (crowd::actions).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ActionDesc {
    /// The clip (name or `#N`); it loops while the action lasts.
    pub clip: String,
    /// The mask it plays on (the character's or this crowd's); default `upper`.
    pub mask: String,
    /// Chance that an agent with no action starts this one within a second, 0 to 1.
    pub probability: f32,
    /// Seconds an action lasts, `[min, max]`.
    pub duration: [f32; 2],
    /// Seconds to blend in and out.
    pub blend_in: f32,
    pub blend_out: f32,
    /// Only agents carrying one of these props (as named in `[[crowd.props]]`) play it.
    pub props: Vec<String>,
}

impl Default for ActionDesc {
    fn default() -> Self {
        ActionDesc {
            clip: String::new(),
            mask: "upper".into(),
            probability: 0.05,
            duration: [2.0, 5.0],
            blend_in: 0.35,
            blend_out: 0.45,
            props: Vec::new(),
        }
    }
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
            heading_deg: 0.0,
            half_angle_deg: 30.0,
            inner_radius: 0.0,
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
            plant_feet: true,
            rig: None,
            skinning: SkinningMode::Lbs,
            explicit_from_lod: None,
            vertex_anim_fps: 30.0,
            vertex_anim_bits: 16,
            masks: Default::default(),
            actions: Vec::new(),
            sockets: Default::default(),
            props: Vec::new(),
            props_max_lod: 3,
            variety: None,
            talk: Vec::new(),
            key_lines: Default::default(),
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

    /// Radius of the disc (or outer radius of the sector) the agents start in (m).
    pub fn placement_radius(&self) -> f32 {
        if let Some(r) = self.radius {
            return r;
        }
        match self.placement {
            Placement::Sector => {
                // The area `count` agents need at `spacing` (10 % to spare); a sector of
                // half-angle h (rad) between radii a and b has area h (b^2 - a^2).
                let area = self.count as f32 * self.spacing * self.spacing * 1.1;
                let half = self.half_angle_deg.to_radians().max(1e-3);
                (self.inner_radius * self.inner_radius + area / half).sqrt()
            }
            _ => self.spacing * (self.count as f32 / std::f32::consts::PI).sqrt() * 1.05,
        }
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
    for (i, c) in scene.crowds.iter_mut().enumerate() {
        let t = Table::Crowd(i);
        // Keys checked when the scene loads (against its characters) rather than here.
        let mut keys: Vec<String> = vec!["clips.gait_blend".to_string()];
        keys.extend(c.masks.keys().map(|m| format!("masks.{m}")));
        keys.extend(c.sockets.keys().map(|m| format!("sockets.{m}")));
        for k in 0..c.actions.len() {
            keys.push(format!("actions#{k}.clip"));
            keys.push(format!("actions#{k}.mask"));
            keys.push(format!("actions#{k}.props"));
        }
        for k in 0..c.props.len() {
            keys.push(format!("props#{k}.prop"));
            keys.push(format!("props#{k}.socket"));
        }
        for k in 0..c.talk.len() {
            keys.push(format!("talk#{k}.lines"));
            keys.push(format!("talk#{k}.phonemes"));
            keys.push(format!("talk#{k}.clips"));
        }
        for k in keys {
            let line = locate(text, &t, &k).0;
            c.key_lines.insert(k, line);
        }
    }
    scene.source = Some(path.to_path_buf());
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
