//! The `horde` command line's subcommands and their flags (clap), with the help text every
//! `--help` prints; `main.rs` hands them over to the jobs.

use clap::Subcommand;
use horde::frame::SkinningMode;
use horde::jobs::bench::{BenchBackend, BenchSkinning};
use horde::jobs::stress::StressMode;
use horde::jobs::{self, pose::Backend};
use std::path::PathBuf;

#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum LodMode {
    On,
    Off,
    Compare,
}

#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum OnOff {
    On,
    Off,
}

#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum IkMode {
    On,
    Off,
    Compare,
}

#[derive(Subcommand)]
pub(crate) enum Cmd {
    /// List Vulkan devices with driver names and versions; with --verbose also the limits horde
    /// sizes its buffers and dispatches by (horde devices --verbose).
    Devices {
        /// Also print maxStorageBufferRange, maxUniformBufferRange, maxMemoryAllocationSize,
        /// maxComputeWorkGroupCount, maxDrawIndirectCount and the storage buffer size horde
        /// chunks its crowds by.
        #[arg(long, short)]
        verbose: bool,
    },
    /// Joint tree, clips, meshes, materials and textures of an asset (.glb, .gltf, .bvh or
    /// builtin:humanoid); for a BVH also the units it was read in.
    Info { asset: String },
    /// Play a humanoid's clips on another humanoid (BVH, glTF or built-in): bones mapped by
    /// their rig mappings, rest poses aligned, root motion scaled by the leg-length ratio, foot
    /// contacts kept planted with IK; writes the target with the new clips added, each named
    /// `<clip>@<source file>`, as GLB (horde retarget SOURCE TARGET --out OUT.glb).
    Retarget {
        /// The humanoid whose motion is taken.
        source: String,
        /// The humanoid that plays it.
        target: String,
        /// One clip of the source (name or index; default: every clip).
        #[arg(long)]
        clip: Option<String>,
        /// Rig override files (`[bones]`, as `horde rig --rig`) for the source and the target.
        #[arg(long, value_name = "MAP.toml")]
        rig_source: Option<PathBuf>,
        #[arg(long, value_name = "MAP.toml")]
        rig_target: Option<PathBuf>,
        /// Leave the feet as the rotations put them (no contact cleanup).
        #[arg(long)]
        no_cleanup: bool,
        #[arg(long, value_name = "OUT.glb")]
        out: PathBuf,
        /// Also measure naive, adjusted and adjusted + cleanup retargets (foot sliding, bone
        /// lengths, hand and foot path error, ground penetration): a table, and JSON here.
        #[arg(long, value_name = "REPORT.json")]
        report: Option<PathBuf>,
    },
    /// The humanoid rig mapping of a skeleton: which node is the hips, each thigh, shin, foot,
    /// hand... (22 canonical bones), found from names across Mixamo, Blender, CMU, Unreal and
    /// numbered conventions and checked against the rest pose; its confidence, checks and what
    /// is missing (horde rig ASSET [--json OUT.json|-] [--rig MAP.toml]).
    Rig {
        asset: String,
        /// Override file: `[bones]` with `canonical = "node name"` (`""` unmaps), e.g.
        /// `"thigh.L" = "leg_joint_L_1"`.
        #[arg(long, value_name = "MAP.toml")]
        rig: Option<PathBuf>,
        /// Write JSON (`-` for standard output) instead of the text table.
        #[arg(long, value_name = "OUT.json")]
        json: Option<PathBuf>,
    },
    /// The skinned pose at an exact time as JSON: world matrices of the skin joints and skinned
    /// world-space positions per primitive (morph targets applied first, then skinning; a
    /// rigid mesh with morph targets is listed too, on its node's transform). Clips loop: a time past the clip's end wraps
    /// (t mod duration); the end itself samples the last keys.
    Pose {
        asset: String,
        /// Clip name, or index for unnamed clips (default: clip 0).
        #[arg(long)]
        clip: Option<String>,
        /// Seconds (finite, >= 0).
        #[arg(long, allow_hyphen_values = true, required_unless_present = "layers")]
        time: Option<f64>,
        /// Pose a layer stack from a TOML file instead of one clip: per layer a clip, time,
        /// weight, optional mask, optional `additive = true` and reference pose (README,
        /// "Layers file").
        #[arg(long, value_name = "LAYERS.toml", conflicts_with_all = ["clip", "time"])]
        layers: Option<PathBuf>,
        /// Attach a prop at a socket, SOCKET=PROP (repeatable): builtin:sword, builtin:rifle,
        /// builtin:box, builtin:hat, builtin:backpack or a glTF file; sockets: the model's
        /// (built-in: hand.L, hand.R, head_top, back, carry) or any node name.
        #[arg(long = "prop", value_name = "SOCKET=PROP")]
        props: Vec<String>,
        #[arg(long, value_enum, default_value = "gpu")]
        backend: Backend,
        /// How vertices move: linear blend skinning, dual quaternions, or explicit playback of
        /// the baked vertex animation (30 samples/s, cached; no joints in the JSON).
        #[arg(long, value_enum, default_value = "lbs")]
        skinning: SkinningMode,
        #[arg(long, value_name = "OUT.json")]
        json: PathBuf,
        /// Also write the posed meshes as Wavefront OBJ.
        #[arg(long, value_name = "OUT.obj")]
        obj: Option<PathBuf>,
        /// Morph-target weights by hand, over the clip's: NAME=VALUE,... (target names as
        /// `horde info` lists them; #K for target K), e.g. thin=1,angle=0.5.
        #[arg(long, value_name = "NAME=VALUE,...")]
        weights: Option<String>,
    },
    /// Render N instances of a character on a grid at one exact time to a PNG; or, given a
    /// scene file (.toml) and --frames, the scene over time as numbered PNGs in --out DIR
    /// and/or an animated GIF (--gif), through the benchmark's runtime (crowd, IK, LOD); or,
    /// with --lipsync CLIP.json, a lip-sync clip played on the character's face as numbered
    /// PNGs in --out DIR (morphed on the GPU, face close-up).
    /// horde render builtin:humanoid --lipsync hello.json --out frames/
    Render {
        /// .glb / .gltf path or builtin:humanoid; or a scene .toml (with --frames).
        asset: String,
        #[arg(long)]
        clip: Option<String>,
        /// Seconds (finite, >= 0); wraps past the clip's end.
        #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
        time: f64,
        /// Render a layer stack from a TOML file instead of one clip (as `pose --layers`).
        #[arg(long, value_name = "LAYERS.toml", conflicts_with_all = ["clip", "time"])]
        layers: Option<PathBuf>,
        /// Attach a prop at a socket, SOCKET=PROP (repeatable), as `pose --prop`.
        #[arg(long = "prop", value_name = "SOCKET=PROP")]
        props: Vec<String>,
        #[arg(long, default_value_t = 1)]
        instances: u32,
        /// WIDTHxHEIGHT (default 1280x720; for a scene, its resolution).
        #[arg(long)]
        size: Option<String>,
        /// The PNG to write; for a scene or --lipsync, the folder of frame_NNNNN.png (created
        /// if missing).
        #[arg(long, value_name = "FILE.png|DIR")]
        out: Option<PathBuf>,
        /// How vertices move: lbs, dqs, or explicit (the baked vertex animation).
        #[arg(long, value_enum, default_value = "lbs")]
        skinning: SkinningMode,
        /// A scene: frames to simulate and render. With --lipsync: frames to render, at
        /// k / fps seconds (default: the whole clip, from 0 to its end; fewer stops early,
        /// with a note on stderr, and more hold the clip's last key).
        #[arg(long)]
        frames: Option<u32>,
        /// Play a lip-sync clip (`horde lipsync` JSON) on the character's morph targets, as a
        /// frame sequence: --out is then a folder of frame_NNNNN.png. Each channel drives the
        /// target of the same name (a channel the model lacks is an error); the body plays
        /// --clip from --time alongside. The camera defaults to --view face.
        #[arg(long, value_name = "CLIP.json", conflicts_with = "gif")]
        lipsync: Option<PathBuf>,
        /// With --lipsync: frames per second (default: the clip's `fps`).
        #[arg(long)]
        fps: Option<f64>,
        /// The camera: full (every instance, from the front and above; the default) or face
        /// (a close-up of the first instance's face, the region its morph targets move; the
        /// default with --lipsync). Not for a scene (its [camera] decides).
        #[arg(long, value_enum)]
        view: Option<jobs::render::Framing>,
        /// Scene only: keep every K-th frame (the first always).
        #[arg(long, default_value_t = 1)]
        every: u32,
        /// Scene only: also (or instead) write the kept frames as an animated GIF (scaled to
        /// at most 640 pixels wide, frame delay = K x the scene's time step).
        #[arg(long, value_name = "OUT.gif")]
        gif: Option<PathBuf>,
        /// Scene only: the crowd's foot IK and look-at (CPU, one frame ahead), as in bench.
        #[arg(long, value_enum, default_value = "on")]
        ik: OnOff,
    },
    /// The crowd benchmark (the main job): frames of a scene with the CPU crowd update,
    /// per-pass GPU times from timestamp queries (median, p95, min, max), frame wall time,
    /// optionally the CPU path beside the GPU, memory by category, foot sliding, and a sweep
    /// over instance counts with a plot. A progress bar runs on stderr; a table ends it.
    Bench {
        /// Scene file (TOML, see scenes/); default: the built-in default scene
        /// (5,000 humanoids over hilly terrain, identical to scenes/default.toml).
        scene: Option<PathBuf>,
        /// Measured frames (default: the scene's `frames`).
        #[arg(long)]
        frames: Option<u32>,
        /// Frames run before measuring (default: the scene's `warmup`).
        #[arg(long)]
        warmup: Option<u32>,
        /// Total instances, shared among the scene's crowds in proportion (default: as the scene says).
        #[arg(long)]
        instances: Option<u32>,
        /// Also measure these total instance counts, e.g. 1000,2000,5000,10000,20000.
        #[arg(long, value_delimiter = ',')]
        sweep: Vec<u32>,
        /// Measured frames per sweep point.
        #[arg(long, default_value_t = 5)]
        sweep_frames: u32,
        /// Image size WIDTHxHEIGHT (default: the scene's `resolution`).
        #[arg(long)]
        size: Option<String>,
        /// Write the report as JSON (schema in the README).
        #[arg(long, value_name = "OUT.json")]
        json: Option<PathBuf>,
        /// Write the last frame as PNG.
        #[arg(long, value_name = "OUT.png")]
        png: Option<PathBuf>,
        /// Write the sweep plot (per-pass median ms against instances) as PNG.
        #[arg(long, value_name = "OUT.png")]
        plot: Option<PathBuf>,
        /// gpu: the Vulkan passes; cpu: the oracle on the CPU (rayon); both: each on the same frames.
        #[arg(long, value_enum, default_value = "gpu")]
        backend: BenchBackend,
        /// Refuse to run when the estimated device memory exceeds this many MiB
        /// (default: 90 % of the largest device-local heap).
        #[arg(long, value_name = "MIB")]
        memory_budget: Option<u64>,
        /// on: GPU frustum culling + LOD by projected size; off: every instance at LOD0;
        /// compare: on, then the same scene again with it off, and the speed-up
        /// (default: the scene's [lod] enabled).
        #[arg(long, value_enum)]
        lod: Option<LodMode>,
        /// Projected bounding-sphere radius in pixels above which LOD0, LOD1 and LOD2 are used,
        /// e.g. 190,60,11 (default: derived per character from --lod-error-px).
        #[arg(long, value_delimiter = ',')]
        lod_px: Option<Vec<f32>>,
        /// Largest screen-space simplification error in pixels when deriving LOD thresholds
        /// from meshoptimizer's error per LOD (default: the scene's [lod] error_px, 1).
        #[arg(long)]
        lod_error_px: Option<f32>,
        /// Animation LOD: resample clips every N frames at LOD0..LOD3, e.g. 1,1,2,4
        /// (default: the scene's [lod] animation_every).
        #[arg(long, value_delimiter = ',')]
        anim_every: Option<Vec<u32>>,
        /// Skinned-vertex pool size in vertices (default: every instance at LOD0, capped at
        /// 32 Mi vertices with LOD on); when it runs out instances drop to coarser LODs.
        #[arg(long)]
        pool_vertices: Option<u64>,
        /// How instances below the impostor size are drawn: impostors (animated, from the
        /// character's atlas, baked on first use and cached), mesh (LOD3), or compare
        /// (impostors, then the same scene with meshes, and the ratio) (default: the scene's
        /// [lod] impostors, true).
        #[arg(long, value_enum)]
        far: Option<jobs::bench::FarMode>,
        /// Projected radius in pixels (the LOD measure) at or below which an instance is an
        /// impostor (default: the scene's [lod] impostor_px, else derived from the atlas: the
        /// largest size at which it is not magnified; above a LOD threshold it takes that
        /// LOD's band too).
        #[arg(long)]
        impostor_px: Option<f32>,
        /// CPU IK corrections (two-bone foot placement on the terrain, heads turned to the
        /// camera with CCD) for instances near the camera, computed one frame ahead while
        /// the GPU works; compare: also run without IK and report the overlap.
        #[arg(long, value_enum, default_value = "on")]
        ik: IkMode,
        /// IK range: metres from the camera.
        #[arg(long, default_value_t = 25.0)]
        ik_range: f32,
        /// Most instances solved per frame (the first ones in range).
        #[arg(long, default_value_t = 512)]
        ik_max: usize,
        /// Also measure with these IK instance caps, e.g. 0,64,256,1024.
        #[arg(long, value_delimiter = ',')]
        ik_sweep: Vec<usize>,
        /// How every crowd's vertices move, over the scene's: lbs, dqs, explicit (baked vertex
        /// animation at every LOD), or compare (all LBS, all DQS, and LBS with explicit from
        /// LOD2, in one process: per-pass times, memory, frame ratio, error against LBS).
        #[arg(long, value_enum)]
        skinning: Option<BenchSkinning>,
        /// Measure where the mesh draw's time goes: full (the real pass), flat (constant-colour
        /// fragment shader), depth-only (no colour writes), no-raster (vertices pulled, then
        /// sent behind the far plane), or compare (full, then the other three, in one process).
        #[arg(long, value_enum)]
        draw_probe: Option<jobs::bench::BenchDrawProbe>,
    },
    /// Stress tests of the Vulkan driver: verify (GPU results against the CPU oracle under
    /// load, every K-th frame, a random sample of instances at every LOD and with IK), soak
    /// (memory and frame time for minutes; fails when memory grows) or threads (the same
    /// frames with LP_NUM_THREADS = 1, 2, 4, ...: images and poses must be bit-identical),
    /// ramp (the largest instance count within --budget-ms), memory (allocation failures, a
    /// short pool, an over-budget crowd), churn (renderers and contexts created and destroyed
    /// in a loop) or chaos (random valid scenes, each verified; replay one with --seed).
    /// Prints PASS or FAIL with the reason and exits 1 on FAIL; validation is on unless
    /// --no-validate.
    /// Example: horde stress verify scenes/small.toml --json verify.json
    Stress {
        #[arg(value_enum)]
        mode: StressMode,
        /// Scene file (TOML); default: the built-in default scene.
        scene: Option<PathBuf>,
        /// soak: how long to run (default 10).
        #[arg(long)]
        minutes: Option<f64>,
        /// soak: how long to run, in seconds (wins over --minutes).
        #[arg(long)]
        seconds: Option<f64>,
        /// Seed of the random instance samples.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Write the report (schema in the README).
        #[arg(long, value_name = "OUT.json")]
        json: PathBuf,
        /// soak: memory and frame time against time; ramp: frame time against instances.
        #[arg(long, value_name = "OUT.png")]
        plot: Option<PathBuf>,
        /// verify: check every K-th frame.
        #[arg(long, default_value_t = 10)]
        every: u32,
        /// verify: instances read back and checked per check (per character).
        #[arg(long, default_value_t = 64)]
        sample: usize,
        /// verify, threads: frames to run (default: the scene's frames, at least 30); ramp:
        /// measured frames per point (default 5).
        #[arg(long)]
        frames: Option<u32>,
        /// Image size WIDTHxHEIGHT (default: the scene's resolution).
        #[arg(long)]
        size: Option<String>,
        /// chaos: how many random scenes to run (seeds SEED, SEED+1, ...).
        #[arg(long, default_value_t = 10)]
        runs: u32,
        /// ramp: the frame-time budget in ms (the largest instance count within it is found).
        #[arg(long, default_value_t = 100.0)]
        budget_ms: f64,
        /// Projected radius in pixels above which LOD0, LOD1 and LOD2 are used, e.g. 60,30,10
        /// (default: derived from the characters' simplifier errors, as in bench).
        #[arg(long, value_delimiter = ',')]
        lod_px: Option<Vec<f32>>,
        /// Measure without the validation layer (on by default in stress runs).
        #[arg(long)]
        no_validate: bool,
        /// Test hook: overwrite one palette word on the GPU after FK, so verify must fail.
        #[arg(long, hide = true)]
        test_corrupt_palette: bool,
        /// Test hook: leak this many KiB of touched host memory every frame, so soak must fail.
        #[arg(long, hide = true, default_value_t = 0)]
        test_leak_kib: u32,
        /// threads-child (internal): where to write the image, poses and times.
        #[arg(long, hide = true)]
        child_dir: Option<PathBuf>,
    },
    /// Bake a tangent-space normal map (and optionally ambient occlusion) from a high-detail
    /// mesh onto a low one's UV atlas, in the MikkTSpace basis the renderer uses: rays from the
    /// low surface along its normal through a BVH of the high mesh, edge padding, multithreaded.
    /// Example: horde bake-normals --high builtin:humanoid-high --low builtin:humanoid --out n.png
    BakeNormals {
        /// High-detail mesh: a .glb/.gltf path or builtin:humanoid-high.
        #[arg(long)]
        high: String,
        /// Low mesh with TEXCOORD_0: a .glb/.gltf path or builtin:humanoid.
        #[arg(long)]
        low: String,
        #[arg(long, value_name = "normal.png")]
        out: PathBuf,
        /// Texels per side.
        #[arg(long, default_value_t = 2048)]
        size: u32,
        /// Also write an ambient-occlusion map.
        #[arg(long, value_name = "ao.png")]
        ao: Option<PathBuf>,
        /// Ray distance both ways along the low normal, in model units (default: 1 % of the
        /// low mesh's bounding-box diagonal).
        #[arg(long)]
        max_distance: Option<f32>,
    },
    /// Render variants of one scene side by side as a labelled grid PNG, to see what a
    /// technique changes.
    ///
    /// Writes OUT/EXPERIMENT.png, plus OUT/EXPERIMENT-diff.png (|A - B| x 4) where a difference
    /// image helps; `all` renders every experiment and writes OUT/index.html explaining them.
    /// Each cell's caption gives the triangle count and the GPU times measured on this run.
    ///
    /// Experiments:
    ///
    ///   lighting       the built-in humanoid close up, per-vertex (Gouraud) vs per-pixel lighting
    ///                  with the normal map; difference image.
    ///
    ///   normal-map     the low mesh without its normal map, with the baked map, and the
    ///                  1.1M-triangle builtin:humanoid-high it was baked from; triangle counts and
    ///                  GPU draw times.
    ///
    ///   interpolation  one joint at one time, three ways: slerp (the GPU sampler), component-wise
    ///                  lerp of rotation matrices (not re-orthonormalised: the arm shrinks and
    ///                  shears) and nlerp, on a two-key 150-degree arm swing at its midpoint.
    ///
    ///   long-arc       slerp the short way vs the long way between two keys with dot < 0, at
    ///                  t = 0, 0.25, 0.5, 0.75, 1.
    ///
    ///   lod            one character at LOD0..LOD3 with triangle counts and simplifier errors, and
    ///                  a crowd tinted by the LOD the GPU chose (red 0, yellow 1, green 2, blue 3).
    ///
    ///   impostor       a far crowd as full meshes, LOD3 meshes and animated impostors, with
    ///                  differences, and one instance at the switch size: mesh, impostor.
    ///
    ///   ik             nine humanoids idling on a hillside with foot IK off (feet float or sink)
    ///                  and on (two-bone IK onto the terrain), with the planted feet's distance
    ///                  from the ground.
    ///
    ///   ccd            CCD vs two-bone vs FABRIK reaching one target with the left arm, drawn as
    ///                  lines, with each joint's rotation: CCD loads the joints near the hand.
    ///
    ///   retarget       CMU walk, CMU hop and the built-in's run retargeted onto CesiumMan, the
    ///                  built-in and Gobot (naive, adjusted, adjusted + cleanup): five frames
    ///                  over one stride from the side, with `retarget --report`'s metrics.
    ///
    ///   skinning       LBS vs dual quaternions vs explicit playback on a twisted cylinder and a
    ///                  forearm twisted 150 degrees.
    ///
    ///   explicit       explicit vertex keyframes at 30, 10 and 5 samples/s against the skeletal
    ///                  pose on a fast swing.
    ///
    ///   layers         full-body aim while moving vs walk on the lower body + aim on the upper
    ///                  vs + an additive lean, over one stride.
    ///
    ///   additive       an additive lean on the idle pose at weights 0, 0.5 and 1.
    ///
    ///   props          props at sockets: the built-in with a rifle, hat, backpack, box and
    ///                  sword; CesiumMan with a sword and hat.
    ///
    ///   variety        the same 16 agents with per-agent colours and heights off and on.
    ///
    ///   face           the built-in face close up: every muscle unit at weight 1, then the
    ///                  expressions of data/face.toml.
    ///
    ///   morph          the GPU morph stage vs the oracle on AnimatedMorphCube and the built-in
    ///                  face, with the difference.
    ///
    ///   visemes        the 15 visemes on the built-in face, then the frames of a spoken word
    ///                  ("spoon") at 12 fps with phoneme and viseme.
    #[command(verbatim_doc_comment)]
    Compare {
        /// An experiment above (lighting, normal-map, ..., visemes), or all.
        experiment: String,
        /// Output folder (created if missing).
        #[arg(long, default_value = "out/compare", value_name = "DIR")]
        out: PathBuf,
        /// Size of each cell, WIDTHxHEIGHT (at most 4096x4096).
        #[arg(long, default_value = "400x400")]
        size: String,
    },
    /// Bake an asset's animated impostor atlas (views around the character x phase frames of
    /// its locomotion clips and its rest pose, rasterised on the CPU from the CPU oracle's
    /// poses; props left out) into a .hia file; the format is in the README.
    /// horde bake-impostors builtin:humanoid --out humanoid.hia --png humanoid-impostor.png
    #[command(verbatim_doc_comment)]
    BakeImpostors {
        /// .glb / .gltf path or builtin:humanoid.
        asset: String,
        /// The atlas file, written atomically.
        #[arg(long, value_name = "OUT.hia")]
        out: PathBuf,
        /// Views around the character per pitch row [default: 12].
        #[arg(long)]
        yaws: Option<u32>,
        /// Pitch of each row of views, degrees above the horizon, ascending, within -89 to 89
        /// [default: 0,20,40].
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        pitches: Option<Vec<f32>>,
        /// Phase frames per clip [default: 16].
        #[arg(long)]
        phases: Option<u32>,
        /// Texels per cell side, at least 4 [default: 48].
        #[arg(long)]
        cell: Option<u32>,
        /// Clips to bake (names or #index), comma-separated; default: idle, walk and run
        /// (those the model has), else every clip.
        #[arg(long, value_delimiter = ',')]
        clips: Vec<String>,
        /// The most both images may take, MiB [default: 64].
        #[arg(long, value_name = "MIB")]
        budget_mib: Option<f32>,
        /// Also write a preview: the albedo over grey beside the normals.
        #[arg(long, value_name = "PREVIEW.png")]
        png: Option<PathBuf>,
    },
    /// Bake an asset's clips as explicit vertex animation (every vertex of every LOD at every
    /// sample, through the CPU oracle) into a .hva file; the format is in the README. Scenes
    /// with skinning = "explicit" or explicit_from_lod bake on first use and cache instead.
    BakeVertexAnim {
        /// .glb / .gltf path or builtin:humanoid.
        asset: String,
        /// A clip to bake (name or #index), repeatable; default: every clip.
        #[arg(long = "clip")]
        clips: Vec<String>,
        /// Samples per second (1 to 240).
        #[arg(long, default_value_t = 30.0)]
        fps: f32,
        /// Bits per position component: 16 (relative to each clip's box) or 32 (float).
        #[arg(long, default_value_t = 16)]
        quantize: u32,
        /// How the samples are skinned: lbs or dqs.
        #[arg(long, value_enum, default_value = "lbs")]
        skinning: SkinningMode,
        #[arg(long, value_name = "OUT.hva")]
        out: PathBuf,
    },
    /// Lip sync: a spoken line to a clip of face muscle-unit weights (the built-in face's morph
    /// targets, or another model's through --map), as JSON, or as a .glb of the built-in
    /// humanoid (or --model) whose animation `lipsync` is the clip's morph weights. Timing from text through espeak-ng
    /// (which also writes the matching audio with --wav-out), from a phoneme file (a timing file,
    /// or a Papagayo/Moho .dat switch file), or, the fallback, from a WAV alone: jaw_drop and
    /// lips_part then follow the loudness only. Phonemes become visemes, visemes unit weights,
    /// with coarticulation (data/lipsync/*.toml; README, "lipsync").
    /// horde lipsync --text "Hello world" --out hello.json --wav-out hello.wav
    /// horde lipsync --phonemes line.txt --out line.glb
    #[command(verbatim_doc_comment)]
    Lipsync {
        /// Words to speak (needs the espeak-ng library: apt-get install espeak-ng libespeak-ng-dev).
        #[arg(long, conflicts_with = "phonemes")]
        text: Option<String>,
        /// A phoneme file: `START END PHONEME` lines in seconds (README, "Phoneme timing file"),
        /// or a Papagayo/Moho switch file ending in .dat.
        #[arg(long, value_name = "FILE")]
        phonemes: Option<PathBuf>,
        /// Audio: alone, the amplitude fallback (jaw and lips open with the loudness, no
        /// visemes); with --phonemes, the clip lasts as long as the audio.
        #[arg(long, value_name = "FILE.wav")]
        wav: Option<PathBuf>,
        /// The clip: .json (README, "Lip-sync clip JSON"), or .glb: the model with one
        /// animation, `lipsync`, of morph-target weights (LINEAR, the clip's keys).
        #[arg(long, value_name = "OUT.json|OUT.glb")]
        out: PathBuf,
        /// With --text: write the synthesised audio (mono 16-bit PCM, 22,050 Hz).
        #[arg(long, value_name = "FILE.wav")]
        wav_out: Option<PathBuf>,
        /// Keys per second of the clip (closures add keys between frames).
        #[arg(long, default_value_t = 30.0)]
        fps: f64,
        /// Frame rate of a .dat switch file.
        #[arg(long, default_value_t = 24.0)]
        dat_fps: f64,
        /// espeak-ng voice (espeak-ng --voices lists them).
        #[arg(long, default_value = "en-us")]
        voice: String,
        /// espeak-ng speaking rate, words a minute (80 to 450; default 175).
        #[arg(long, value_name = "WPM")]
        rate: Option<u32>,
        /// TOML map, `[targets]` of `unit = "target name"`: write those targets' channels instead
        /// of the face units (README, "Unit map").
        #[arg(long, value_name = "MAP.toml")]
        map: Option<PathBuf>,
        /// With --out OUT.glb: the model written, whose morph targets the clip's channels name
        /// (a .glb/.gltf file, e.g. with --map; default builtin:humanoid).
        #[arg(long, value_name = "MODEL")]
        model: Option<String>,
    },
    /// Write a built-in character as a glTF 2.0 binary (.glb).
    ExportBuiltin {
        out: PathBuf,
        #[arg(long, default_value = "humanoid")]
        name: String,
        /// Influences per vertex: 4, or 8 for the humanoid's test variant (smoother weights
        /// over the nearby bones at the shoulders and hips, written as JOINTS_1/WEIGHTS_1).
        #[arg(long, default_value_t = 4)]
        influences: usize,
    },
}
