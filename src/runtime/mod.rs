//! The runtime: a scene brought to life (its characters loaded, its terrain built, its crowds
//! placed) and the per-frame hand-over from the CPU crowd update to the GPU instance lists,
//! with its IK; and the CPU path beside it. `bench`, `stress` and `render` of a scene drive it.

pub mod cpu_path;
mod fit;
pub use fit::{fit_terrain, set_total_instances};
pub mod load;
mod records;
pub use load::{load_asset, load_asset_with};
mod resolve;

use resolve::{resolve_layers, resolve_props};

use crate::anim::explicit::{Quantize, VertexAnim};
use crate::asset::Model;
use crate::bake::vertex_anim::VaOptions;
use crate::crowd::agents::Crowd;
use crate::crowd::blend_space::BlendSpace;
use crate::crowd::foot_ik::{solve_crowd, IkRig, IkSettings};
use crate::crowd::scene::{auto_frame, Scene};
use crate::crowd::sim_lod::SimView;
use crate::crowd::terrain::Terrain;
use crate::error::{usage, Result};

/// A small hash-based tint so a crowd is not one colour: ±12 % per channel, deterministic.
pub fn tint(i: u32) -> [f32; 4] {
    let h = i.wrapping_mul(0x9E37_79B9).rotate_left(13).wrapping_mul(0x85EB_CA6B);
    let c = |s: u32| 0.88 + 0.24 * ((h >> s) & 0xff) as f32 / 255.0;
    [c(0), c(8), c(16), 1.0]
}
use crate::crowd::talk::Talk;
use crate::frame::{CharacterSpec, Explicit};
use crate::passes::morph::TargetNumbering;
use crate::passes::types::{FrameGpu, IkInstanceGpu, InstanceGpu, MorphActiveGpu};
use bytemuck::Zeroable;
use cpu_path::CpuInstance;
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

/// Load a scene file, or the built-in default scene.
pub fn load_scene(path: Option<&Path>) -> Result<Scene> {
    match path {
        Some(p) => crate::crowd::scene::load(p).map_err(|e| usage(e.to_string())),
        None => Ok(crate::crowd::scene::default_scene()),
    }
}

pub struct SceneRun {
    pub scene: Scene,
    pub models: Vec<Model>,
    /// Per crowd: its baked vertex animation when some of its LODs play it (explicit).
    pub vertex_anims: Vec<Option<VertexAnim>>,
    /// Per crowd: its character's impostor atlas, when the scene draws far crowds as impostors.
    pub impostors: Vec<Option<crate::anim::impostor::ImpostorAtlas>>,
    pub terrain: Terrain,
    pub crowds: Vec<Crowd>,
    /// Per crowd: GPU instance parameters of the current frame. After [`SceneRun::update`]
    /// every record is whole; after [`SceneRun::advance`] only the world matrices, IK and
    /// morph fields are, and [`SceneRun::submit`] completes the records the renderer reads
    /// (records.rs).
    pub instances: Vec<Vec<InstanceGpu>>,
    /// Per crowd: are some of its records partial ([`SceneRun::advance`]).
    partial: Vec<bool>,
    /// Image size the simulation LOD's view is for.
    view_size: (u32, u32),
    /// Camera eye and target (world), fixed at the start.
    camera: (Vec3, Vec3),
    /// IK corrections per crowd (empty lists when off or the character has no rig).
    /// Compact per crowd: `ik[c][k]` corrects agent `ik_agents[c][k]`, whose instance's
    /// `ik` field is k.
    pub ik: Vec<Vec<IkInstanceGpu>>,
    pub ik_agents: Vec<Vec<u32>>,
    ik_rigs: Vec<Option<IkRig>>,
    /// Per crowd: why its character has no IK rig; said once, at the first frame with IK on.
    ik_missing: Vec<Option<String>>,
    pub ik_settings: Option<IkSettings>,
    /// Per crowd: its talking agents (`[[crowd.talk]]`), the numbering of its character's
    /// morph targets, and this frame's compact list of active targets.
    talk: Vec<Option<Talk>>,
    numbering: Vec<TargetNumbering>,
    pub morphs: Vec<Vec<MorphActiveGpu>>,
    /// Scene seconds simulated so far (the talk schedule's clock).
    time: f64,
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
    pub fn new(mut scene: Scene) -> Result<SceneRun> {
        let terrain = Terrain::new(&scene.terrain);
        let mut models = Vec::new();
        let mut crowds = Vec::new();
        let mut vertex_anims = Vec::new();
        let mut rig_maps = Vec::new();
        let mut talk = Vec::new();
        let label = scene_label(scene.source.as_deref());
        for i in 0..scene.crowds.len() {
            let mut model = crate::runtime::load_asset(&scene.crowds[i].character)?;
            let map = resolve::crowd_rig(&model, &scene.crowds[i])?;
            // Clips from other files are retargeted onto the character first.
            resolve::retarget_clip_files(&mut model, &map, &mut scene.crowds[i])
                .map_err(|e| usage(format!("{}: {e}", scene.crowds[i].character)))?;
            // Clip speeds left to "auto" are measured from the motion (retarget::locomotion).
            resolve::resolve_speeds(&mut model, &map, &mut scene.crowds[i])
                .map_err(|e| usage(format!("{}: {e}", scene.crowds[i].character)))?;
            rig_maps.push(map);
            let desc = &scene.crowds[i];
            let space = BlendSpace::from_model(&model, desc).map_err(|e| usage(e.to_string()))?;
            if let Some(e) = space.gait_band_error() {
                return Err(resolve::scene_error(&scene, desc, "clips.gait_blend", e));
            }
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
            talk.push(match desc.talk.is_empty() {
                true => None,
                false => Some(Talk::new(&model, &desc.talk, &format!("{label}: crowd[{i}]")).map_err(usage)?),
            });
            models.push(model);
        }
        let numbering = models.iter().map(TargetNumbering::new).collect();
        let impostors = models.iter().map(|_| None).collect();
        let morphs = models.iter().map(|_| Vec::new()).collect();
        let instances: Vec<Vec<InstanceGpu>> = crowds.iter().map(|c| Vec::with_capacity(c.len())).collect();
        let found: Vec<std::result::Result<IkRig, String>> =
            models.iter().zip(&rig_maps).map(|(m, r)| IkRig::from_map_why(m, r)).collect();
        let ik_rigs = found.iter().map(|r| r.as_ref().ok().copied()).collect();
        let ik_missing = found.into_iter().map(|r| r.err()).collect();
        let ik = crowds.iter().map(|_| Vec::new()).collect();
        let ik_agents = crowds.iter().map(|_| Vec::new()).collect();
        let mut run = SceneRun {
            scene,
            models,
            vertex_anims,
            impostors,
            terrain,
            crowds,
            partial: vec![false; instances.len()],
            instances,
            view_size: (0, 0),
            camera: (Vec3::ZERO, Vec3::ONE),
            ik,
            ik_agents,
            ik_rigs,
            ik_missing,
            ik_settings: None,
            talk,
            numbering,
            morphs,
            time: 0.0,
        };
        run.camera = run.place_camera();
        run.view_size = (run.scene.resolution[0], run.scene.resolution[1]);
        run.write_instances();
        Ok(run)
    }

    /// Advance every crowd by `dt` seconds and refresh the instance lists. Far and off-screen
    /// agents (for the view of [`SceneRun::set_view_size`]) steer less often: the scene's
    /// `[lod] steer_every`.
    pub fn update(&mut self, dt: f32) {
        self.move_crowds(dt);
        self.write_instances();
    }

    /// [`SceneRun::update`] for a frame that goes to a renderer next ([`SceneRun::submit`]):
    /// the records get their world matrices (and IK and morph fields) now, and the rest only
    /// for the agents the renderer's pre-test keeps, in `submit`. At 100,000 agents and a tenth
    /// in view that is most of the records' cost (27 MB a frame written otherwise).
    pub fn advance(&mut self, dt: f32) {
        self.move_crowds(dt);
        self.write_worlds();
    }

    fn move_crowds(&mut self, dt: f32) {
        let (w, h) = self.view_size;
        let f = self.frame_constants(w, h);
        let view =
            SimView::new(Mat4::from_cols_array_2d(&f.view_proj), self.camera.0, f.proj_scale, self.scene.lod.sim());
        for c in &mut self.crowds {
            c.update_in_view(dt, &self.terrain, Some(&view));
        }
        self.time += dt as f64;
    }

    /// Whether any crowd has `[[crowd.talk]]`.
    pub fn talks(&self) -> bool {
        self.talk.iter().any(|t| t.is_some())
    }

    /// This frame's morph load over all crowds: agents talking, active (instance, target)
    /// pairs, and the vertex deltas those targets carry at LOD0.
    pub fn morph_load(&self) -> (usize, usize, usize) {
        let talking = self.instances.iter().flatten().filter(|i| i.morph_count > 0).count();
        let active = self.morphs.iter().map(|l| l.len()).sum();
        let mut deltas = 0;
        for (ci, list) in self.morphs.iter().enumerate() {
            let (m, n) = (&self.models[ci], &self.numbering[ci]);
            for a in list {
                let p = n.prim_base.partition_point(|&b| b <= a.target_index) - 1;
                deltas += m.primitives[p].morphs[(a.target_index - n.prim_base[p]) as usize].vertices.len();
            }
        }
        (talking, active, deltas)
    }

    /// This frame's morph weights of the talking agents into the compact lists, and their
    /// instances pointed at them (the others keep morph_count 0).
    fn write_morphs(&mut self) {
        let eye = self.camera.0;
        let mut w = Vec::new();
        for (ci, talk) in self.talk.iter_mut().enumerate() {
            let list = &mut self.morphs[ci];
            list.clear();
            let Some(talk) = talk else { continue };
            let reach = talk.reach();
            for (i, inst) in self.instances[ci].iter_mut().enumerate() {
                let pos = Vec3::new(inst.world[3][0], inst.world[3][1], inst.world[3][2]);
                if pos.distance(eye) > reach {
                    continue;
                }
                if talk.weights(i as u32, pos, eye, self.time, &mut w) {
                    (inst.morph_first, inst.morph_count) = self.numbering[ci].push_active(&w, list);
                }
            }
        }
    }

    pub fn morph_slices(&self) -> Vec<&[MorphActiveGpu]> {
        self.morphs.iter().map(|v| v.as_slice()).collect()
    }

    /// The image size frames are rendered at (default: the scene's `resolution`): what the
    /// simulation LOD's view is.
    pub fn set_view_size(&mut self, width: u32, height: u32) {
        self.view_size = (width.max(1), height.max(1));
    }

    /// The same inputs for the CPU path, crowd `ci` (every record completed first, after
    /// [`SceneRun::advance`]).
    pub fn cpu_instances(&mut self, ci: usize, out: &mut Vec<CpuInstance>) {
        self.complete_all();
        out.clear();
        out.extend(self.instances[ci].iter().map(|g| CpuInstance {
            world: Mat4::from_cols_array_2d(&g.world),
            layers: {
                let active = g.active_layers();
                std::array::from_fn(|k| active.get(k).copied().unwrap_or_default())
            },
        }));
    }

    /// [`SceneRun::solve_ik_among`] for every instance.
    pub fn solve_ik(&mut self) -> IkFrame {
        self.solve_ik_among(None)
    }

    /// Solve the IK corrections of this frame's poses (on rayon's workers) for every crowd
    /// whose character has a rig; instances out of range get none, and given `among` (per
    /// crowd, ascending: the instances the renderer will test, [`SceneRun::prepare_read`]),
    /// so do the instances not in it, which are out of view (IK there changes no pixel).
    /// Heads look at the camera.
    /// Without IK settings, crowds whose `[[crowd.talk]]` asks for it still turn their
    /// talkers' heads to the camera (look-at only, within the talk distance).
    pub fn solve_ik_among(&mut self, among: Option<&[Vec<u32>]>) -> IkFrame {
        let talk_look =
            |t: &Option<Talk>| t.as_ref().and_then(|t| t.groups.iter().any(|g| g.look_at).then(|| t.reach()));
        let look_only: Vec<Option<f32>> = self.talk.iter().map(talk_look).collect();
        let settings = match &self.ik_settings {
            Some(s) => *s,
            None if look_only.iter().any(|r| r.is_some()) => IkSettings { foot_ik: false, ..Default::default() },
            None => return IkFrame::default(),
        };
        let mut settings = settings;
        settings.look_at = Some(self.camera.0);
        let t0 = std::time::Instant::now();
        let mut solved = 0;
        for (ci, why) in self.ik_missing.iter_mut().enumerate() {
            if let Some(why) = why.take() {
                eprintln!("note: {}: no foot IK or look-at for this crowd ({why})", self.scene.crowds[ci].character);
            }
        }
        for (ci, crowd) in self.crowds.iter().enumerate() {
            // A crowd that plays baked vertex animation at every LOD has no skeleton to correct.
            let all_explicit = self.scene.crowds[ci].explicit_from() == Some(0);
            let mut settings = settings;
            let skip = match (self.ik_settings.is_some(), look_only[ci]) {
                (true, _) => false,
                (false, Some(reach)) => {
                    settings.range_m = reach;
                    false
                }
                (false, None) => true,
            };
            match &self.ik_rigs[ci] {
                Some(rig) if !all_explicit && !skip => {
                    let st = solve_crowd(
                        &self.models[ci],
                        rig,
                        crowd,
                        &self.terrain,
                        self.camera.0,
                        &settings,
                        among.map(|r| r[ci].as_slice()),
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

    /// One frame of the runtime: advance the crowds by the scene's time step, run the
    /// renderer's pre-test, solve the IK (when on) of the instances it keeps and submit the
    /// frame to `r` with the IK lists, without waiting. Returns the times of the frame that
    /// last used the slot (see `Renderer::submit`).
    pub fn step(
        &mut self,
        r: &mut crate::frame::Renderer,
        width: u32,
        height: u32,
    ) -> Result<Option<crate::frame::FrameTimes>> {
        self.set_view_size(width, height);
        self.advance(self.scene.time_step);
        let consts = self.frame_constants(width, height);
        let read = self.prepare_read(r, &consts);
        self.solve_ik_among(Some(&read));
        self.complete(&read);
        self.submit_completed(r, &consts)
    }

    /// Submit this frame's instances to `r` with their IK and morph lists (see
    /// `Renderer::submit_with`), without waiting; after [`SceneRun::advance`], first complete
    /// the records `r` will read.
    pub fn submit(
        &mut self,
        r: &mut crate::frame::Renderer,
        consts: &FrameGpu,
    ) -> Result<Option<crate::frame::FrameTimes>> {
        self.complete_read(r, consts);
        self.submit_completed(r, consts)
    }

    /// [`SceneRun::submit`] without completing the records: only right after
    /// [`SceneRun::complete_read`], or [`SceneRun::prepare_read`] and [`SceneRun::complete`],
    /// with the same renderer and constants.
    pub fn submit_completed(
        &self,
        r: &mut crate::frame::Renderer,
        consts: &FrameGpu,
    ) -> Result<Option<crate::frame::FrameTimes>> {
        let ik_lists = self.ik_slices();
        let any_ik = self.ik_settings.is_some() || self.ik.iter().any(|l| !l.is_empty());
        let morph_lists = self.morph_slices();
        let lists = crate::frame::FrameLists { ik: any_ik.then_some(ik_lists.as_slice()), morphs: Some(&morph_lists) };
        Ok(r.submit_with(consts, &self.instance_slices(), lists, true)?)
    }

    /// Every crowd's impostor atlas ([`SceneRun::impostors`]), from the cache or baked (on
    /// first use, with a line on stderr; bake/impostor.rs). Crowds of the same character share
    /// one cache entry.
    pub fn load_impostors(&mut self) -> Result<()> {
        let opts = crate::bake::impostor::ImpostorOptions::default();
        for (i, m) in self.models.iter().enumerate() {
            if self.impostors[i].is_none() {
                self.impostors[i] = Some(crate::bake::impostor::cached(m, &opts)?);
            }
        }
        Ok(())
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
                    impostor: self.impostors[i].as_ref(),
                }
            })
            .collect()
    }
}
