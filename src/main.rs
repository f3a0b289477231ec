//! The `horde` command line.

mod cli;

use clap::Parser;
use cli::{Cmd, IkMode, LodMode, OnOff};
use horde::jobs::bench::BenchArgs;
use horde::jobs::stress::StressArgs;
use horde::jobs::{self, pose::PoseArgs, render::RenderArgs, render_scene::SceneRenderArgs, GpuArgs};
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
    /// BVH files: metres per file unit (default: detected from the skeleton's height as
    /// metres, centimetres, millimetres, inches, feet or CMU mocap units; `info` says which).
    #[arg(long, global = true, value_name = "METRES", allow_hyphen_values = true)]
    bvh_scale: Option<f32>,
    #[command(subcommand)]
    cmd: Cmd,
}

fn run(cli: Cli) -> horde::Result<()> {
    let gpu = GpuArgs { device: cli.device, validate: cli.validate };
    let load = horde::asset::LoadOptions { bvh_scale: cli.bvh_scale };
    match cli.cmd {
        Cmd::Devices { verbose } => jobs::devices::run(verbose),
        Cmd::Stress {
            mode,
            scene,
            minutes,
            seconds,
            seed,
            json,
            plot,
            every,
            sample,
            frames,
            size,
            runs,
            budget_ms,
            lod_px,
            no_validate,
            test_corrupt_palette,
            test_leak_kib,
            child_dir,
        } => {
            let passed = jobs::stress::run(&StressArgs {
                mode,
                scene,
                minutes,
                seconds,
                seed,
                json,
                plot,
                every,
                sample,
                frames,
                size,
                runs,
                budget_ms,
                lod_px: fixed::<3, f32>("--lod-px", lod_px)?,
                validate: !no_validate,
                corrupt_palette: test_corrupt_palette,
                leak_kib: test_leak_kib,
                child_dir,
                gpu,
            })?;
            if !passed {
                std::process::exit(1);
            }
            Ok(())
        }
        Cmd::Info { asset } => jobs::info::run(&asset, &load),
        Cmd::Retarget { source, target, clip, rig_source, rig_target, no_cleanup, out, report } => {
            jobs::retarget::run(&jobs::retarget::RetargetArgs {
                source,
                target,
                clip,
                rig_source,
                rig_target,
                cleanup: !no_cleanup,
                out,
                report,
                load,
            })
        }
        Cmd::Rig { asset, rig, json } => jobs::rig::run(&jobs::rig::RigArgs { asset, rig, json, load }),
        Cmd::Pose { asset, clip, time, layers, props, backend, skinning, json, obj, weights } => {
            let time = time.unwrap_or(0.0);
            let args = PoseArgs { asset, clip, time, layers, props, backend, skinning, json, obj, weights, gpu, load };
            jobs::pose::run(&args)
        }
        Cmd::Render {
            asset,
            clip,
            time,
            layers,
            props,
            instances,
            size,
            out,
            skinning,
            frames,
            every,
            gif,
            ik,
            lipsync,
            fps,
            view,
        } => {
            if asset.ends_with(".toml") {
                if lipsync.is_some() || fps.is_some() || view.is_some() {
                    return Err(horde::error::usage(format!(
                        "{asset}: --lipsync, --fps and --view are for a model; a scene's [camera] and crowds decide"
                    )));
                }
                let Some(frames) = frames else {
                    return Err(horde::error::usage(format!("{asset}: a scene renders over time: give --frames N")));
                };
                let ik = ik == OnOff::On;
                let scene = PathBuf::from(asset);
                return jobs::render_scene::run(&SceneRenderArgs { scene, frames, every, out, gif, size, ik, gpu });
            }
            if gif.is_some() || (frames.is_some() && lipsync.is_none()) {
                return Err(horde::error::usage(format!(
                    "--frames and --gif are for a scene file (or --frames with --lipsync); {asset} is not one"
                )));
            }
            let Some(out) = out else {
                let what = if lipsync.is_some() { "DIR (the folder of frames)" } else { "FILE.png" };
                return Err(horde::error::usage(format!("render: --out {what} is required")));
            };
            let size = size.unwrap_or_else(|| "1280x720".into());
            jobs::render::run(&RenderArgs {
                asset,
                clip,
                time,
                layers,
                props,
                instances,
                size,
                out,
                skinning,
                view,
                lipsync,
                frames,
                fps,
                gpu,
            })
        }
        Cmd::Bench {
            scene,
            frames,
            warmup,
            instances,
            sweep,
            sweep_frames,
            size,
            json,
            png,
            plot,
            backend,
            memory_budget,
            lod,
            lod_px,
            lod_error_px,
            anim_every,
            pool_vertices,
            far,
            impostor_px,
            ik,
            ik_range,
            ik_max,
            ik_sweep,
            skinning,
            draw_probe,
        } => jobs::bench::run(&BenchArgs {
            scene,
            frames,
            warmup,
            instances,
            sweep,
            sweep_frames,
            size,
            json,
            png,
            plot,
            backend,
            memory_budget_mib: memory_budget,
            lod: jobs::bench::LodChoice {
                mode: lod.map(|m| match m {
                    LodMode::On => jobs::bench::LodMode::On,
                    LodMode::Off => jobs::bench::LodMode::Off,
                    LodMode::Compare => jobs::bench::LodMode::Compare,
                }),
                lod_px: fixed::<3, f32>("--lod-px", lod_px)?,
                error_px: lod_error_px,
                anim_every: fixed::<4, u32>("--anim-every", anim_every)?,
                pool_vertices,
                far,
                impostor_px,
            },
            ik: (ik != IkMode::Off).then(|| horde::crowd::foot_ik::IkSettings {
                range_m: ik_range,
                max_instances: ik_max,
                ..Default::default()
            }),
            ik_compare: ik == IkMode::Compare,
            ik_sweep,
            skinning,
            draw_probe,
            gpu,
        }),
        Cmd::Compare { experiment, out, size } => {
            jobs::compare::run(&jobs::compare::CompareArgs { experiment, out, size, gpu })
        }
        Cmd::ExportBuiltin { out, name, influences } => jobs::export::run(&name, influences, &out),
        Cmd::Lipsync { text, phonemes, wav, out, wav_out, fps, dat_fps, voice, rate, map, model } => {
            jobs::lipsync::run(&jobs::lipsync::LipsyncArgs {
                text,
                phonemes,
                wav,
                out,
                wav_out,
                fps,
                dat_fps,
                voice,
                rate,
                map,
                model,
            })
        }
        Cmd::BakeImpostors { asset, out, yaws, pitches, phases, cell, clips, budget_mib, png } => {
            jobs::bake_impostors::run(&jobs::bake_impostors::BakeImpostorsArgs {
                asset,
                out,
                yaws,
                pitches,
                phases,
                cell,
                clips,
                budget_mib,
                png,
            })
        }
        Cmd::BakeVertexAnim { asset, clips, fps, quantize, skinning, out } => {
            jobs::bake_vertex_anim::run(&jobs::bake_vertex_anim::BakeVaArgs {
                asset,
                clips,
                fps,
                quantize,
                skinning,
                out,
            })
        }
        Cmd::BakeNormals { high, low, out, size, ao, max_distance } => {
            if !(16..=16384).contains(&size) {
                return Err(horde::error::usage(format!("--size {size}: must be 16 to 16384")));
            }
            let st = horde::bake::run_bake(&high, &low, &out, size, ao.as_deref(), max_distance)?;
            eprintln!("baked {} texels ({} hits, {} misses) in {:.2} s", st.texels, st.hits, st.misses, st.seconds);
            Ok(())
        }
    }
}

/// A comma-separated flag that must have exactly N values (clap's `num_args` counts the
/// arguments before splitting them at commas, so it cannot check `A,B,C`).
fn fixed<const N: usize, T: Copy + std::fmt::Display>(flag: &str, v: Option<Vec<T>>) -> horde::Result<Option<[T; N]>> {
    match v {
        None => Ok(None),
        Some(v) if v.len() == N => Ok(Some(std::array::from_fn(|i| v[i]))),
        Some(v) => {
            let got: Vec<String> = v.iter().map(|x| x.to_string()).collect();
            Err(horde::error::usage(format!("{flag} {}: needs exactly {N} comma-separated values", got.join(","))))
        }
    }
}

fn main() {
    if let Err(e) = run(Cli::parse()) {
        let msg = e.to_string().replace('\n', " ");
        eprintln!("horde: error: {msg}");
        std::process::exit(1);
    }
}
