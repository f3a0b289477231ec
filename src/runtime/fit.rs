//! Scaling a scene to another number of agents (`bench --instances`, the sweep, `stress
//! ramp`): the counts, and a terrain large enough for them.

use crate::crowd::Scene;

/// Scale the crowds' counts so they add up to `total` (each crowd keeps its share, at least 1),
/// keeping their spacing; then [`fit_terrain`]. Returns the terrain's (old, new) side when it
/// had to grow.
pub fn set_total_instances(scene: &mut Scene, total: u32) -> Option<(f32, f32)> {
    let sum: u64 = scene.crowds.iter().map(|c| c.count as u64).sum::<u64>().max(1);
    let mut left = total;
    let n = scene.crowds.len();
    for (i, c) in scene.crowds.iter_mut().enumerate() {
        let share = if i + 1 == n { left } else { ((c.count as u64 * total as u64) / sum).max(1) as u32 };
        c.count = share.min(left).max(1);
        left = left.saturating_sub(c.count);
    }
    fit_terrain(scene)
}

/// Largest terrain resolution [`fit_terrain`] sets (cells per side).
const FIT_MAX_RESOLUTION: u32 = 1024;

/// Grow the terrain when a crowd's start area no longer fits on it, the rule a scene file is
/// held to (`scene_validate`: the area within `terrain.size / 2` of the origin), to hold it
/// with a spacing (or 2 m) to spare. Without this a crowd given more agents at the same
/// spacing (`--instances`, the sweep) reaches past the edge, and the agents there are all
/// moved onto the edge line: a pile-up that a real scene cannot have, whose neighbour queries
/// made the sweep's 100,000-agent frame 0.4 s of crowd update. A scene that passes the rule
/// is left as it is. The resolution grows with the side (the cell size stays, at most
/// [`FIT_MAX_RESOLUTION`] cells); the hills keep their size (the gentle tilt across the
/// terrain is relative to its side, so it flattens). Returns (old, new) side when it grew.
pub fn fit_terrain(scene: &mut Scene) -> Option<(f32, f32)> {
    let t = &mut scene.terrain;
    let reach =
        |c: &crate::crowd::scene::CrowdDesc| c.placement_half_extent() + c.centre[0].abs().max(c.centre[1].abs());
    let fits = scene.crowds.iter().all(|c| reach(c) <= 0.5 * t.size);
    let need = scene.crowds.iter().map(|c| reach(c) + c.spacing.max(2.0)).fold(0.0f32, f32::max);
    let old = t.size;
    if fits || !need.is_finite() {
        return None;
    }
    let size = (2.0 * need).ceil().min(100_000.0);
    if size <= old {
        return None;
    }
    let cells = (t.resolution as f64 * size as f64 / old.max(1.0) as f64).ceil();
    t.resolution = (cells as u32).clamp(t.resolution, FIT_MAX_RESOLUTION.max(t.resolution));
    t.size = size;
    Some((old, size))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Agents the start clamp moved onto the terrain's edge line: they share the largest |x|
    /// or |z| exactly (jittered grid positions do not).
    fn on_edge(scene: &Scene) -> usize {
        let run = super::super::SceneRun::new(scene.clone()).unwrap();
        let a = run.crowds[0].agents();
        let mx = a.iter().map(|a| a.pos.x.abs()).fold(0.0, f32::max);
        let mz = a.iter().map(|a| a.pos.y.abs()).fold(0.0, f32::max);
        a.iter().filter(|a| a.pos.x.abs() == mx || a.pos.y.abs() == mz).count()
    }

    #[test]
    fn a_grown_crowd_gets_a_terrain_it_fits_on_at_its_spacing() {
        let scene = crate::crowd::default_scene();
        let (size, res) = (scene.terrain.size, scene.terrain.resolution);
        // The default scene fits as it is, and so does a smaller crowd.
        assert_eq!(fit_terrain(&mut scene.clone()), None);
        assert!(on_edge(&scene) <= 2);
        assert_eq!(set_total_instances(&mut scene.clone(), 2000), None, "fewer agents: the terrain stays");
        // A crowd whose start area just fits (as scene files may) is left alone.
        let mut tight = scene.clone();
        tight.terrain.size = 2.0 * tight.crowds[0].placement_half_extent() + 0.1;
        assert_eq!(fit_terrain(&mut tight), None);
        // 100,000 at the default spacing (2.2 m): a 317-agent grid, 697 m a side.
        let mut big = scene.clone();
        big.crowds[0].count = 100_000;
        let before = on_edge(&big);
        assert!(before > 1000, "the unfitted scene should pile agents on the edge: {before}");
        let (from, to) = fit_terrain(&mut big).expect("must grow");
        assert_eq!((from, big.terrain.size), (size, to));
        assert!(to > 697.0 && to < 720.0, "{to} m");
        assert!(on_edge(&big) <= 2, "nobody starts on the edge");
        // The cell size is kept, and the scene passes the rule scene files are held to.
        let cell = |s: &Scene| s.terrain.size / s.terrain.resolution as f32;
        assert!((cell(&big) - size / res as f32).abs() < 0.01, "{} m cells", cell(&big));
        let text = format!(
            "[terrain]\nsize = {}\nresolution = {}\n[[crowd]]\ncharacter = \"builtin:humanoid\"\ncount = 100000\nplacement = \"grid\"\nspacing = 2.2\n",
            big.terrain.size, big.terrain.resolution
        );
        crate::crowd::scene::parse(&text, std::path::Path::new("fitted.toml")).expect("a fitted scene is valid");
        // Far past the cap, the resolution stops at FIT_MAX_RESOLUTION.
        let mut huge = scene;
        set_total_instances(&mut huge, 4_000_000).expect("must grow");
        assert_eq!(huge.terrain.resolution, FIT_MAX_RESOLUTION);
    }
}
