//! `horde stress chaos --seed S --runs N`: random valid scenes back to back, each checked by
//! `verify` for a few frames. Scene k is generated from seed S + k alone, so
//! `--seed S+k --runs 1` replays it; a failing run's scene file is also written beside the
//! report. Characters: the built-in humanoid and, when `../shared/assets` is beside the
//! repository, the Fox (with its clip mapping and centimetre scale).

use super::verify::{verify, VerifyReport, VerifySettings};
use super::Rng;
use crate::runtime::SceneRun;
use serde::Serialize;
use std::path::{Path, PathBuf};

#[derive(Clone, Debug, Serialize)]
pub struct ChaosRun {
    pub seed: u64,
    pub instances: u32,
    pub resolution: [u32; 2],
    pub lod: bool,
    pub ik: bool,
    pub instances_checked: u64,
    pub mismatch_count: u64,
    /// The failure, if any (the scene file is then beside the report).
    pub failure: Option<String>,
}

#[derive(Clone, Debug, Default, Serialize)]
pub struct ChaosReport {
    pub runs: Vec<ChaosRun>,
    pub failures: Vec<String>,
}

fn fox_path() -> Option<PathBuf> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/assets/gltf/Fox/Fox.glb");
    p.is_file().then_some(p)
}

/// A random valid scene file; `true` when it asks for IK.
pub fn scene_text(seed: u64) -> (String, bool) {
    let mut r = Rng::new(seed, 0xc4a05);
    let f = |r: &mut Rng, lo: f32, hi: f32| r.range(lo, hi);
    let (w, h) = (64 + r.below(400) as u32, 36 + r.below(240) as u32);
    let lod = r.below(3) != 0;
    let every = [1 + r.below(2), 1 + r.below(3), 1 + r.below(4), 1 + r.below(4)];
    let mut t = format!(
        "name = \"chaos {seed}\"\nresolution = [{w}, {h}]\nframes = 6\nwarmup = 0\nseed = {}\n\n[camera]\nauto = true\n\n[terrain]\nsize = {:.1}\nresolution = {}\nheight = {:.2}\nhills = {:.1}\nseed = {}\n\n[lod]\nenabled = {lod}\nerror_px = {:.2}\nanimation_every = [{}, {}, {}, {}]\n",
        r.below(1000),
        // Large enough for any crowd below (radius up to ~30 m, centre 10 m off the origin).
        f(&mut r, 150.0, 200.0),
        16 + r.below(48),
        f(&mut r, 0.0, 3.0),
        f(&mut r, 10.0, 40.0),
        r.below(100),
        f(&mut r, 0.5, 4.0),
        every[0], every[1], every[2], every[3]
    );
    let placements = ["grid", "disc", "random"];
    let behaviours = ["wander", "goals", "idle"];
    for k in 0..1 + r.below(2) {
        let fox = fox_path().filter(|_| r.below(3) == 0);
        let lo = f(&mut r, 0.3, 1.5);
        let common = format!(
            "count = {}\nplacement = \"{}\"\nspacing = {:.2}\ncentre = [{:.1}, 0.0]\nspeed = [{lo:.2}, {:.2}]\nbehaviour = \"{}\"\n",
            1 + r.below(150),
            placements[r.below(3)],
            f(&mut r, 1.2, 4.0),
            k as f32 * 20.0 - 10.0,
            lo + f(&mut r, 0.0, 2.0),
            behaviours[r.below(3)]
        );
        match fox {
            Some(p) => t += &format!(
                "\n[[crowd]]\ncharacter = \"{}\"\n{common}scale = 0.01\nfeet = [\"b_LeftFoot02_018\", \"b_RightFoot02_022\"]\n\n[crowd.clips]\nidle = {{ name = \"Survey\" }}\nwalk = {{ name = \"Walk\", speed = 0.9 }}\nrun = {{ name = \"Run\", speed = 3.5 }}\n",
                p.display()
            ),
            None => t += &format!("\n[[crowd]]\ncharacter = \"builtin:humanoid\"\n{common}"),
        }
    }
    (t, r.below(2) == 0)
}

pub fn chaos(
    ctx: &std::sync::Arc<crate::gpu::Context>,
    seed: u64,
    runs: u32,
    out_dir: &Path,
    progress: &dyn Fn(u32),
) -> crate::Result<ChaosReport> {
    let mut rep = ChaosReport::default();
    for k in 0..runs {
        progress(k);
        let s = seed.wrapping_add(k as u64);
        let (text, ik) = scene_text(s);
        let path = out_dir.join(format!("chaos-{s}.toml"));
        let scene = crate::crowd::scene::parse(&text, &path)
            .map_err(|e| crate::error::usage(format!("chaos seed {s}: generated an invalid scene: {e}")))?;
        let (w, h) = (scene.resolution[0], scene.resolution[1]);
        let (opts, _, _) = super::super::bench::LodChoice::default().resolve(&scene)?;
        let lod = opts.lod;
        let mut run = SceneRun::new(scene)?;
        run.ik_settings = ik.then(crate::crowd::foot_ik::IkSettings::default);
        let settings =
            VerifySettings { frames: 6, every: 3, sample: 16, seed: s, width: w, height: h, corrupt_palette: false };
        let result: crate::Result<VerifyReport> = verify(ctx, &mut run, opts, &settings, &|_| {});
        let (checked, mismatches, failure) = match result {
            Ok(v) if v.mismatch_count == 0 => (v.instances_checked, 0, None),
            Ok(v) => {
                let m = &v.mismatches[0];
                (
                    v.instances_checked,
                    v.mismatch_count,
                    Some(format!("instance {} at LOD{} on frame {}: {}", m.instance, m.lod, m.frame, m.what)),
                )
            }
            Err(e) => (0, 0, Some(e.to_string())),
        };
        if let Some(f) = &failure {
            crate::error::write_atomic(&path, text.as_bytes())?;
            rep.failures.push(format!("seed {s} ({}): {f}", path.display()));
        }
        rep.runs.push(ChaosRun {
            seed: s,
            instances: run.total_instances(),
            resolution: [w, h],
            lod,
            ik,
            instances_checked: checked,
            mismatch_count: mismatches,
            failure,
        });
    }
    Ok(rep)
}

#[cfg(test)]
mod tests {
    #[test]
    fn generated_scenes_parse_and_a_seed_gives_the_same_scene() {
        for s in 0..50 {
            let (t, _) = super::scene_text(s);
            crate::crowd::scene::parse(&t, std::path::Path::new("chaos.toml"))
                .unwrap_or_else(|e| panic!("seed {s}: {e}\n{t}"));
            assert_eq!(super::scene_text(s).0, t);
        }
        assert_ne!(super::scene_text(1).0, super::scene_text(2).0);
    }
}
