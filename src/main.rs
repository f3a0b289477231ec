//! The `horde` command line.

use clap::{Parser, Subcommand};
use horde::jobs::{
    self, bench::BenchArgs, pose::Backend, pose::PoseArgs, render::RenderArgs, GpuArgs,
};
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "horde",
    version,
    about = "Crowds of skinned characters animated and rendered with Vulkan compute, headless (lavapipe or any Vulkan 1.3 device)."
)]
struct Cli {
    /// Use the Vulkan device whose name contains this (case-insensitive); default: HORDE_DEVICE,
    /// else the first discrete GPU, else integrated, else a CPU device such as lavapipe.
    #[arg(long, global = true, value_name = "NAME")]
    device: Option<String>,
    /// Turn on VK_LAYER_KHRONOS_validation (always on in debug builds and with HORDE_VALIDATE=1);
    /// any message then makes the command fail.
    #[arg(long, global = true)]
    validate: bool,
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// List Vulkan devices with driver names and versions.
    Devices,
    /// Joint tree, clips, meshes, materials and textures of an asset (.glb, .gltf or builtin:humanoid).
    Info { asset: String },
    /// The skinned pose at an exact time as JSON: world matrices of the skin joints and skinned
    /// world-space positions per primitive. Clips loop: a time past the clip's end wraps
    /// (t mod duration); the end itself samples the last keys.
    Pose {
        asset: String,
        /// Clip name, or index for unnamed clips (default: clip 0).
        #[arg(long)]
        clip: Option<String>,
        /// Seconds (finite, >= 0).
        #[arg(long, allow_hyphen_values = true)]
        time: f64,
        #[arg(long, value_enum, default_value = "gpu")]
        backend: Backend,
        #[arg(long, value_name = "OUT.json")]
        json: PathBuf,
        /// Also write the posed meshes as Wavefront OBJ.
        #[arg(long, value_name = "OUT.obj")]
        obj: Option<PathBuf>,
    },
    /// Render N instances of a character on a grid at one exact time to a PNG.
    Render {
        /// .glb / .gltf path or builtin:humanoid.
        asset: String,
        #[arg(long)]
        clip: Option<String>,
        /// Seconds (finite, >= 0); wraps past the clip's end.
        #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
        time: f64,
        #[arg(long, default_value_t = 1)]
        instances: u32,
        #[arg(long, default_value = "1280x720")]
        size: String,
        #[arg(long, value_name = "FILE.png")]
        out: PathBuf,
    },
    /// Crowd benchmark: per-pass GPU times (timestamp queries), median/p95/min/max, JSON report.
    Bench {
        /// Character: builtin:humanoid or a glTF path.
        #[arg(default_value = "builtin:humanoid")]
        asset: String,
        #[arg(long)]
        clip: Option<String>,
        #[arg(long, default_value_t = 1000)]
        instances: u32,
        #[arg(long, default_value_t = 30)]
        frames: u32,
        #[arg(long, default_value_t = 3)]
        warmup: u32,
        #[arg(long, default_value = "1280x720")]
        size: String,
        #[arg(long, value_name = "OUT.json")]
        json: Option<PathBuf>,
        /// The last frame as PNG.
        #[arg(long, value_name = "OUT.png")]
        png: Option<PathBuf>,
    },
    /// Write a built-in character as a glTF 2.0 binary (.glb).
    ExportBuiltin {
        out: PathBuf,
        #[arg(long, default_value = "humanoid")]
        name: String,
    },
}

fn run(cli: Cli) -> horde::Result<()> {
    let gpu = GpuArgs {
        device: cli.device,
        validate: cli.validate,
    };
    match cli.cmd {
        Cmd::Devices => jobs::devices::run(),
        Cmd::Info { asset } => jobs::info::run(&asset),
        Cmd::Pose {
            asset,
            clip,
            time,
            backend,
            json,
            obj,
        } => jobs::pose::run(&PoseArgs {
            asset,
            clip,
            time,
            backend,
            json,
            obj,
            gpu,
        }),
        Cmd::Render {
            asset,
            clip,
            time,
            instances,
            size,
            out,
        } => jobs::render::run(&RenderArgs {
            asset,
            clip,
            time,
            instances,
            size,
            out,
            gpu,
        }),
        Cmd::Bench {
            asset,
            clip,
            instances,
            frames,
            warmup,
            size,
            json,
            png,
        } => jobs::bench::run(&BenchArgs {
            asset,
            clip,
            instances,
            frames,
            warmup,
            size,
            json,
            png,
            gpu,
        }),
        Cmd::ExportBuiltin { out, name } => jobs::export::run(&name, &out),
    }
}

fn main() {
    if let Err(e) = run(Cli::parse()) {
        let msg = e.to_string().replace('\n', " ");
        eprintln!("horde: error: {msg}");
        std::process::exit(1);
    }
}
