//! A scene brought to life: its characters loaded, its terrain built, its crowds placed, and
//! the per-frame hand-over from the CPU crowd update to the GPU instance lists.

use crate::anim::explicit::{Quantize, VertexAnim};
use crate::anim::{Layer, MAX_LAYERS};
use crate::asset::Model;
use crate::bake::vertex_anim::VaOptions;
use crate::crowd::actions::Action;
use crate::crowd::agents::Crowd;
use crate::crowd::blend_space::BlendSpace;
use crate::crowd::foot_ik::{solve_crowd, IkRig, IkSettings};
use crate::crowd::scene::{auto_frame, Scene};
use crate::crowd::terrain::Terrain;
use crate::error::{usage, Result};
use crate::frame::{CharacterSpec, Explicit};
use crate::jobs::cpu_path::CpuInstance;
use crate::jobs::render::tint;
use crate::passes::types::{FrameGpu, IkInstanceGpu, InstanceGpu};
use bytemuck::Zeroable;
use glam::{Mat4, Vec3};
use std::path::Path;

/// Where the scene came from, for reports and errors.
pub fn scene_label(path: Option<&Path>) -> String {
    path.map(|p| p.display().to_string()).unwrap_or_else(|| "default (built in)".into())
}

/// The bake options of a crowd's explicit LODs: its rate and bits, skinned as its near LODs.
pub fn vertex_anim_options(desc: &crate::crowd::scene::CrowdDesc) -> VaOptions {
    VaOptions {
        fps: desc.vertex_anim_fps,
        quantize: Quantize::from_bits(desc.vertex_anim_bits).unwrap_or_default(),
        // The locomotion clips the crowd's blend space plays (explicit playback takes only
        // unmasked normal layers; actions and additive layers need the skeleton).
        clips: [&desc.clips.idle, &desc.clips.walk, &desc.clips.run]
            .iter()
            .filter(|c| !c.name.is_empty())
            .map(|c| c.name.clone())
            .collect(),
        skinning: desc.skinning.skeletal(),
    }
}

/// `file:line: crowd.KEY: msg` for a key recorded when the scene was parsed.
fn scene_error(scene: &Scene, desc: &crate::crowd::CrowdDesc, key: &str, msg: String) -> crate::Error {
    let file = scene.source.as_ref().map_or("scenes/default.toml".to_string(), |p| p.display().to_string());
    let line = desc.key_lines.get(key).copied().unwrap_or(1);
    // `actions#2.clip` is shown as `actions[2].clip`.
    let shown: Vec<String> = key
        .split('.')
        .map(|p| match p.split_once('#') {
            Some((n, k)) => format!("{n}[{k}]"),
            None => p.to_string(),
        })
        .collect();
    usage(format!("{file}:{line}: crowd.{}: {msg}", shown.join(".")))
}

/// A crowd's `[crowd.sockets]` (added to its character) and `[[crowd.props]]` (attached to
/// it); returns each prop's choice for the agents.
fn resolve_props(
    scene: &Scene,
    desc: &crate::crowd::CrowdDesc,
    model: &mut crate::asset::Model,
) -> Result<Vec<crate::crowd::props::PropChoice>> {
    for (name, s) in &desc.sockets {
        let key = format!("sockets.{name}");
        let node = model.skeleton.find(&s.joint).ok_or_else(|| {
            scene_error(scene, desc, &key, format!("unknown joint \"{}\" in {}", s.joint, model.source))
        })?;
        let socket = crate::asset::props::socket_at(name, node, s.offset.into(), s.rotation_deg.into());
        model.sockets.retain(|x| x.name != *name);
        model.sockets.push(socket);
    }
    model.prop_lods = desc.props_max_lod;
    let mut out = Vec::new();
    for (k, p) in desc.props.iter().enumerate() {
        let mesh = crate::asset::props::load_prop(&p.prop)
            .map_err(|e| scene_error(scene, desc, &format!("props#{k}.prop"), e.to_string()))?;
        let bit = model.attach(&mesh, &p.socket).map_err(|e| {
            let msg = e.to_string();
            let msg = msg.split_once(": ").map_or(msg.clone(), |(_, m)| m.to_string());
            scene_error(scene, desc, &format!("props#{k}.socket"), msg)
        })?;
        let joint = model.skeleton.nodes[model.props[bit as usize].node as usize].parent.unwrap_or(0);
        out.push(crate::crowd::props::PropChoice { bit, joint, probability: p.probability });
    }
    Ok(out)
}

/// A crowd's `[crowd.masks]` (added to its character's masks) and `[[crowd.actions]]`,
/// checked against the character: an unknown joint, clip or mask is a `file:line` error.
fn resolve_layers(
    scene: &Scene,
    desc: &crate::crowd::CrowdDesc,
    model: &mut crate::asset::Model,
) -> Result<Vec<Action>> {
    let at = |key: &str, msg: String| scene_error(scene, desc, key, msg);
    for (name, def) in &desc.masks {
        let key = format!("masks.{name}");
        let mask = def.resolve(&model.skeleton, name).map_err(|e| at(&key, format!("{e} in {}", model.source)))?;
        match model.mask_index(name) {
            Some(k) => model.masks[k as usize] = mask,
            None if model.masks.len() >= crate::asset::MAX_MASKS => {
                return Err(at(&key, format!("more than {} masks", crate::asset::MAX_MASKS)))
            }
            None => model.masks.push(mask),
        }
    }
    let mut out = Vec::new();
    for (k, a) in desc.actions.iter().enumerate() {
        let clip = model.find_clip(&a.clip).ok_or_else(|| {
            let names: Vec<String> = model.clips.iter().enumerate().map(|(i, c)| c.label(i)).collect();
            at(
                &format!("actions#{k}.clip"),
                format!("no clip '{}' in {} (clips: {})", a.clip, model.source, names.join(", ")),
            )
        })?;
        let mask = match a.mask.as_str() {
            "" => None,
            m => Some(model.mask_index(m).ok_or_else(|| {
                let names: Vec<&str> = model.masks.iter().map(|m| m.name.as_str()).collect();
                let have =
                    if names.is_empty() { "none; define it in [crowd.masks]".to_string() } else { names.join(", ") };
                at(&format!("actions#{k}.mask"), format!("no mask '{m}' for {} (masks: {have})", model.source))
            })?),
        };
        let mut props = 0;
        for name in &a.props {
            for p in &model.props {
                if p.source == *name || p.source.ends_with(name.as_str()) {
                    props |= 1 << p.bit;
                }
            }
        }
        out.push(Action {
            props,
            clip: clip as u32,
            clip_duration: model.clips[clip].duration,
            mask,
            probability: a.probability,
            duration: a.duration,
            blend_in: a.blend_in,
            blend_out: a.blend_out,
        });
    }
    Ok(out)
}

/// Load a scene file, or the built-in default scene.
pub fn load_scene(path: Option<&Path>) -> Result<Scene> {
    match path {
        Some(p) => crate::crowd::scene::load(p).map_err(|e| usage(e.to_string())),
        None => Ok(crate::crowd::scene::default_scene()),
    }
}

/// Scale the crowds' counts so they add up to `total` (each crowd keeps its share, at least 1).
pub fn set_total_instances(scene: &mut Scene, total: u32) {
    let sum: u64 = scene.crowds.iter().map(|c| c.count as u64).sum::<u64>().max(1);
    let mut left = total;
    let n = scene.crowds.len();
    for (i, c) in scene.crowds.iter_mut().enumerate() {
        let share = if i + 1 == n { left } else { ((c.count as u64 * total as u64) / sum).max(1) as u32 };
        c.count = share.min(left).max(1);
        left = left.saturating_sub(c.count);
    }
}

pub struct SceneRun {
    pub scene: Scene,
    pub models: Vec<Model>,
    /// Per crowd: its baked vertex animation when some of its LODs play it (explicit).
    pub vertex_anims: Vec<Option<VertexAnim>>,
    pub terrain: Terrain,
    pub crowds: Vec<Crowd>,
    /// Per crowd: GPU instance parameters of the current frame.
    pub instances: Vec<Vec<InstanceGpu>>,
    pairs: Vec<(Mat4, [Layer; MAX_LAYERS])>,
    /// Camera eye and target (world), fixed at the start.
    camera: (Vec3, Vec3),
    /// IK corrections per crowd (empty lists when off or the character has no rig).
    /// Compact per crowd: `ik[c][k]` corrects agent `ik_agents[c][k]`, whose instance's
    /// `ik` field is k.
    pub ik: Vec<Vec<IkInstanceGpu>>,
    pub ik_agents: Vec<Vec<u32>>,
    ik_rigs: Vec<Option<IkRig>>,
    pub ik_settings: Option<IkSettings>,
}

/// What one frame's IK cost: wall milliseconds (rayon workers) and instances solved.
#[derive(Clone, Copy, Debug, Default)]
pub struct IkFrame {
    pub ms: f64,
    pub solved: usize,
}

impl SceneRun {
    /// Load every crowd's character (a path was resolved against the scene file's folder by
    /// the scene loader) and place the agents.
    pub fn new(scene: Scene) -> Result<SceneRun> {
        let terrain = Terrain::new(&scene.terrain);
        let mut models = Vec::new();
        let mut crowds = Vec::new();
        let mut vertex_anims = Vec::new();
        for (i, desc) in scene.crowds.iter().enumerate() {
            let mut model = crate::asset::load(&desc.character)?;
            let space = BlendSpace::from_model(&model, desc).map_err(|e| usage(format!("{}: {e}", desc.character)))?;
            let props = resolve_props(&scene, desc, &mut model)?;
            let actions = resolve_layers(&scene, desc, &mut model)?;
            let seed = scene.crowd_seed(i);
            let mut crowd = Crowd::new(desc, &terrain, space, seed).with_actions(actions).with_props(&props, seed);
            if let Some(v) = &desc.variety {
                let variety = v.variety();
                let colours = variety.palettes.iter().any(|p| !p.is_empty());
                if colours && model.region_colours.is_none() {
                    eprintln!(
                        "warning: {}: has no texture regions, so [crowd.variety] colours do not apply (heights do)",
                        model.source
                    );
                }
                crowd = crowd.with_variety(&variety, model.region_colours.as_ref(), seed);
            }
            crowds.push(crowd);
            vertex_anims.push(match desc.explicit_from() {
                Some(_) => Some(crate::bake::vertex_anim::cached(&model, &vertex_anim_options(desc))?),
                None => None,
            });
            models.push(model);
        }
        let instances = crowds.iter().map(|c| Vec::with_capacity(c.len())).collect();
        let ik_rigs = models.iter().map(IkRig::from_model).collect();
        let ik = crowds.iter().map(|_| Vec::new()).collect();
        let ik_agents = crowds.iter().map(|_| Vec::new()).collect();
        let mut run = SceneRun {
            scene,
            models,
            vertex_anims,
            terrain,
            crowds,
            instances,
            pairs: Vec::new(),
            camera: (Vec3::ZERO, Vec3::ONE),
            ik,
            ik_agents,
            ik_rigs,
            ik_settings: None,
        };
        run.camera = run.place_camera();
        run.write_instances();
        Ok(run)
    }

    /// Advance every crowd by `dt` seconds and refresh the instance lists.
    pub fn update(&mut self, dt: f32) {
        for c in &mut self.crowds {
            c.update(dt, &self.terrain);
        }
        self.write_instances();
    }

    fn write_instances(&mut self) {
        for (ci, c) in self.crowds.iter().enumerate() {
            c.write_instances(&mut self.pairs);
            let out = &mut self.instances[ci];
            out.clear();
            out.extend(self.pairs.iter().enumerate().zip(c.agents()).map(|((i, (w, l)), a)| InstanceGpu {
                props: a.props,
                regions: a.regions,
                ..InstanceGpu::with_layers(*w, l, tint(i as u32 + ci as u32 * 7919))
            }));
        }
    }

    /// The same inputs for the CPU path, crowd `ci`.
    pub fn cpu_instances(&self, ci: usize, out: &mut Vec<CpuInstance>) {
        out.clear();
        out.extend(self.instances[ci].iter().map(|g| CpuInstance {
            world: Mat4::from_cols_array_2d(&g.world),
            layers: {
                let active = g.active_layers();
                std::array::from_fn(|k| active.get(k).copied().unwrap_or_default())
            },
        }));
    }

    /// Solve the IK corrections of this frame's poses (on rayon's workers) for every crowd
    /// whose character has a rig; instances out of range get none. Heads look at the camera.
    pub fn solve_ik(&mut self) -> IkFrame {
        let Some(settings) = &self.ik_settings else { return IkFrame::default() };
        let mut settings = *settings;
        settings.look_at = Some(self.camera.0);
        let t0 = std::time::Instant::now();
        let mut solved = 0;
        for (ci, crowd) in self.crowds.iter().enumerate() {
            // A crowd that plays baked vertex animation at every LOD has no skeleton to correct.
            let all_explicit = self.scene.crowds[ci].explicit_from() == Some(0);
            match &self.ik_rigs[ci] {
                Some(rig) if !all_explicit => {
                    let st = solve_crowd(
                        &self.models[ci],
                        rig,
                        crowd,
                        &self.terrain,
                        self.camera.0,
                        &settings,
                        &mut self.ik[ci],
                        &mut self.ik_agents[ci],
                    );
                    solved += st.solved;
                }
                _ => {
                    self.ik[ci].clear();
                    self.ik_agents[ci].clear();
                }
            }
            // The instances were rewritten by `update` with NO_IK; point the solved ones at
            // their entries.
            for (k, &a) in self.ik_agents[ci].iter().enumerate() {
                self.instances[ci][a as usize].ik = k as u32;
            }
        }
        IkFrame { ms: t0.elapsed().as_secs_f64() * 1e3, solved }
    }

    /// The IK corrections of agent `i` of crowd `c` this frame (NONE when it has none).
    pub fn ik_of(&self, c: usize, i: usize) -> IkInstanceGpu {
        match self.instances[c][i].ik {
            crate::passes::types::NO_IK => IkInstanceGpu::NONE,
            k => self.ik[c][k as usize],
        }
    }

    pub fn ik_slices(&self) -> Vec<&[IkInstanceGpu]> {
        self.ik.iter().map(|v| v.as_slice()).collect()
    }

    pub fn camera_eye(&self) -> Vec3 {
        self.camera.0
    }

    pub fn instance_slices(&self) -> Vec<&[InstanceGpu]> {
        self.instances.iter().map(|v| v.as_slice()).collect()
    }

    pub fn total_instances(&self) -> u32 {
        self.crowds.iter().map(|c| c.len() as u32).sum()
    }

    /// Camera eye and target: framing the crowds' start area (`auto`), or as the scene says.
    fn place_camera(&self) -> (Vec3, Vec3) {
        let cam = &self.scene.camera;
        if !cam.auto {
            return (Vec3::from(cam.eye), Vec3::from(cam.target));
        }
        let (mut lo, mut hi) = (glam::Vec2::splat(f32::INFINITY), glam::Vec2::splat(f32::NEG_INFINITY));
        for c in &self.crowds {
            let (a, b) = c.bounds();
            lo = lo.min(a);
            hi = hi.max(b);
        }
        let centre = (lo + hi) * 0.5;
        let half = ((hi - lo) * 0.5).max_element().max(2.0);
        let y = self.terrain.height(centre.x, centre.y);
        let (eye, target) = auto_frame([centre.x, y, centre.y], half, cam.fov_y_deg);
        (Vec3::from(eye), Vec3::from(target))
    }

    /// Frame constants for a `width` x `height` target: camera, light, LOD projection scale.
    pub fn frame_constants(&self, width: u32, height: u32) -> FrameGpu {
        let cam = &self.scene.camera;
        let (eye, target) = self.camera;
        let dist = (eye - target).length();
        let far = dist * 3.0 + self.terrain.half_size() * 3.0;
        let fov = cam.fov_y_deg.to_radians();
        let view = Mat4::look_at_rh(eye, target, Vec3::Y);
        let proj = Mat4::perspective_rh(fov, width as f32 / height as f32, (dist * 0.01).max(0.05), far);
        let l = &self.scene.light;
        let mut f = FrameGpu::zeroed();
        f.view_proj = (proj * view).to_cols_array_2d();
        f.camera_pos = eye.extend(1.0).to_array();
        f.light_dir = Vec3::from(l.direction).normalize_or(Vec3::Y).extend(0.0).to_array();
        f.light_color = (Vec3::from(l.color) * l.intensity * 1.4).extend(0.0).to_array();
        f.ambient = (Vec3::from(l.ambient) * 1.5).extend(0.0).to_array();
        f.proj_scale = crate::frame::proj_scale(fov, height);
        f
    }

    /// One frame of the runtime: advance the crowds by the scene's time step, solve their IK
    /// (when on) and submit the frame to `r` with the IK lists, without waiting. Returns the
    /// times of the frame that last used the slot (see `Renderer::submit`).
    pub fn step(
        &mut self,
        r: &mut crate::frame::Renderer,
        width: u32,
        height: u32,
    ) -> Result<Option<crate::frame::FrameTimes>> {
        self.update(self.scene.time_step);
        self.solve_ik();
        let consts = self.frame_constants(width, height);
        let ik_lists = self.ik_slices();
        let ik = self.ik_settings.is_some().then_some(ik_lists.as_slice());
        Ok(r.submit_with_ik(&consts, &self.instance_slices(), ik, true)?)
    }

    /// What the renderer needs per crowd: model, instances, skinning, vertex animation.
    pub fn characters(&self) -> Vec<CharacterSpec<'_>> {
        (0..self.models.len())
            .map(|i| {
                let desc = &self.scene.crowds[i];
                CharacterSpec {
                    model: &self.models[i],
                    instances: self.crowds[i].len() as u32,
                    skinning: desc.skinning.skeletal(),
                    explicit: self.vertex_anims[i]
                        .as_ref()
                        .map(|anim| Explicit { anim, from_lod: desc.explicit_from().unwrap_or(0) }),
                }
            })
            .collect()
    }
}
