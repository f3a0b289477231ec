//! The per-character tables the compute passes read (gpu::table): the skeleton FK walks, the
//! clips the sample pass samples, and the key grid that spares it a key search. Built once
//! per character by [`super::character::GpuCharacter::new`]; each layout is what its shader
//! decodes.

use super::types::ChannelRefGpu;

/// Node flags of [`skeleton_table`] (`FK_CHAIN`, `FK_STORE` in shaders/fk.wgsl): the node's
/// parent is the node before it, so FK takes the parent's matrix from a register; the node has
/// a child that is not the node after it, so FK keeps its matrix in memory.
pub const FK_CHAIN: u32 = 1;
pub const FK_STORE: u32 = 2;

/// The skeleton as shaders/fk.wgsl reads it, one texel per node, `[parent (0xffffffff for a
/// root), flags, first palette record, palette records]`, then five texels per palette record
/// (the palette entries grouped by the node they follow, in node order): `[entry, 0, 0, 0]`
/// and the rows of its inverse bind matrix as f32 bits.
pub fn skeleton_table(skel: &crate::asset::Skeleton) -> Vec<[u32; 4]> {
    let n = skel.nodes.len();
    let mut by_node: Vec<Vec<u32>> = vec![Vec::new(); n];
    for (e, &entry) in skel.palette.iter().enumerate() {
        by_node[skel.palette_node(entry) as usize].push(e as u32);
    }
    let mut store = vec![false; n];
    let parent = |i: usize| skel.nodes[i].parent.map(|p| p as usize);
    for i in 0..n {
        if let Some(p) = parent(i) {
            if p + 1 != i {
                store[p] = true;
            }
        }
    }
    let mut out = Vec::with_capacity(n + 5 * skel.palette.len());
    let mut first = 0u32;
    for i in 0..n {
        let chain = matches!(parent(i), Some(p) if p + 1 == i);
        let flags = if chain { FK_CHAIN } else { 0 } | if store[i] { FK_STORE } else { 0 };
        let p = parent(i).map_or(u32::MAX, |p| p as u32);
        out.push([p, flags, first, by_node[i].len() as u32]);
        first += by_node[i].len() as u32;
    }
    for &e in by_node.iter().flatten() {
        out.push([e, 0, 0, 0]);
        let ib = skel.palette_inverse_bind(skel.palette[e as usize]);
        for r in 0..4 {
            out.push(ib.row(r).to_array().map(f32::to_bits));
        }
    }
    out
}

/// Keys per second of a channel whose keys are evenly spaced (each within a quarter key of
/// its place on the grid, strictly increasing, at least 3 keys), else 0: the sample pass then
/// finds a key from the time in one step (`find_key` in shaders/sample.wgsl) instead of a
/// binary search, and lands on the same key.
pub fn key_grid(times: &[f32]) -> f32 {
    let n = times.len();
    if n < 3 || times.windows(2).any(|w| w[1] <= w[0]) {
        return 0.0;
    }
    let dt = (times[n - 1] - times[0]) / (n - 1) as f32;
    let even = times.iter().enumerate().all(|(i, &t)| (t - (times[0] + i as f32 * dt)).abs() <= 0.25 * dt);
    if even && dt > 0.0 && (1.0 / dt).is_finite() {
        1.0 / dt
    } else {
        0.0
    }
}

/// The sample pass's table (shaders/sample.wgsl): texel 0 holds the first texel of the
/// channel refs, key times, key values and rest pose, texel 1 those of the masks and the
/// additive references; then the sections: one texel per channel ref and per vec4 value, four
/// key times and four mask weights per texel.
pub fn clip_table(
    channels: &[ChannelRefGpu],
    times: &[f32],
    values: &[[f32; 4]],
    rest: &[[f32; 4]],
    masks: &[f32],
    refs: &[[f32; 4]],
) -> Vec<[u32; 4]> {
    let quads = |v: &[f32]| -> Vec<[u32; 4]> {
        v.chunks(4).map(|c| std::array::from_fn(|i| c.get(i).copied().unwrap_or(0.0).to_bits())).collect()
    };
    let bits = |v: &[[f32; 4]]| -> Vec<[u32; 4]> { v.iter().map(|x| x.map(f32::to_bits)).collect() };
    let sections: [Vec<[u32; 4]>; 6] = [
        channels
            .iter()
            .map(|c| {
                let keys = &times[c.time_offset as usize..(c.time_offset + c.key_count) as usize];
                [c.time_offset, c.value_offset, c.key_count | (c.interpolation << 30), key_grid(keys).to_bits()]
            })
            .collect(),
        quads(times),
        bits(values),
        bits(rest),
        quads(masks),
        bits(refs),
    ];
    let mut base = [0u32; 8];
    let mut at = 2u32;
    for (i, sec) in sections.iter().enumerate() {
        base[i] = at;
        at += sec.len() as u32;
    }
    let mut out = vec![[base[0], base[1], base[2], base[3]], [base[4], base[5], 0, 0]];
    for sec in sections {
        out.extend(sec);
    }
    out
}

#[cfg(test)]
mod key_grid_tests {
    use super::key_grid;

    #[test]
    fn even_keys_have_a_rate_uneven_ones_none() {
        let even: Vec<f32> = (0..31).map(|i| i as f32 / 30.0).collect();
        assert!((key_grid(&even) - 30.0).abs() < 1e-3);
        let mut uneven = even.clone();
        uneven[10] += 0.5 / 30.0;
        assert_eq!(key_grid(&uneven), 0.0, "half a key off the grid");
        assert_eq!(key_grid(&[0.0, 1.0]), 0.0, "two keys need no grid");
        assert_eq!(key_grid(&[0.0, 0.5, 0.5, 1.0]), 0.0, "not strictly increasing");
    }

    /// The shader's grid lookup (its CPU twin, anim::sample::find_key_on_grid) lands on the
    /// binary search's key and fraction on every grid key_grid accepts: jittered keys, times
    /// at keys, a float step either side of them, midpoints, the ends and beyond.
    #[test]
    fn the_grid_lookup_finds_the_binary_searchs_key() {
        use crate::anim::sample::{find_key, find_key_on_grid};
        let mut seed = 7u32;
        let mut rnd = || {
            seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (seed >> 8) as f32 / (1u32 << 24) as f32
        };
        let mut checked = 0;
        for n in 3..40usize {
            for trial in 0..6 {
                let dt = [1.0 / 30.0, 1.0 / 24.0, 0.1, 1.0][trial % 4];
                let jitter = if trial < 2 { 0.0 } else { 0.24 };
                let t0 = rnd() * 2.0 - 1.0;
                let times: Vec<f32> = (0..n)
                    .map(|i| {
                        t0 + i as f32 * dt + if i > 0 && i < n - 1 { (rnd() - 0.5) * 2.0 * jitter * dt } else { 0.0 }
                    })
                    .collect();
                let rate = key_grid(&times);
                if rate == 0.0 {
                    continue;
                }
                let mut probes = vec![t0 - 1.0, times[n - 1] + 1.0];
                for &k in &times {
                    probes.extend([k, f32::from_bits(k.to_bits() - 1), f32::from_bits(k.to_bits() + 1)]);
                }
                probes.extend(times.windows(2).map(|w| 0.5 * (w[0] + w[1])));
                for t in probes {
                    assert_eq!(find_key_on_grid(&times, t, rate), find_key(&times, t), "n {n}, t {t}, times {times:?}");
                    checked += 1;
                }
            }
        }
        assert!(checked > 10_000, "{checked} probes");
    }

    #[test]
    fn the_builtin_clips_are_on_a_grid() {
        let m = crate::asset::builtin::build_humanoid();
        let on = m.clips.iter().flat_map(|c| &c.channels).filter(|ch| key_grid(&ch.times) > 0.0).count();
        let all: usize = m.clips.iter().map(|c| c.channels.len()).sum();
        assert_eq!(on, all, "channels of the built-in's clips on a key grid");
    }
}

#[cfg(test)]
mod clip_table_tests {
    use super::*;

    /// The texels shaders/sample.wgsl decodes: the section starts, then each section where
    /// they say, a channel as [time offset, value offset, keys | interpolation << 30, rate].
    #[test]
    fn sections_sit_where_the_header_says() {
        let ch = [ChannelRefGpu { time_offset: 0, value_offset: 0, key_count: 5, interpolation: 2 }];
        let times = [0.0, 0.25, 0.5, 0.75, 1.0];
        // Distinct values everywhere, so a section read one texel off fails.
        let values: Vec<[f32; 4]> = (0..15).map(|i| [i as f32, 0.5, 0.25, 0.125]).collect();
        let rest: Vec<[f32; 4]> = (0..3).map(|i| [100.0 + i as f32, 1.0, 1.0, 1.0]).collect();
        let masks: Vec<f32> = (0..6).map(|i| 0.1 * i as f32).collect();
        let refs = [[3.0f32, 4.0, 5.0, 6.0], [7.0, 8.0, 9.0, 10.0]];
        let t = clip_table(&ch, &times, &values, &rest, &masks, &refs);
        let [c, tm, vb, rb] = t[0];
        let [m, a, _, _] = t[1];
        assert_eq!(t[c as usize], [0, 0, 5 | (2 << 30), 4.0f32.to_bits()]);
        assert_eq!(t[tm as usize + 1], [1.0f32.to_bits(), 0, 0, 0], "the fifth key time, zero-padded");
        assert_eq!(t[tm as usize][1], 0.25f32.to_bits());
        let bits = |v: [f32; 4]| v.map(f32::to_bits);
        for (i, x) in values.iter().enumerate() {
            assert_eq!(t[vb as usize + i], bits(*x), "value {i}");
        }
        for (i, x) in rest.iter().enumerate() {
            assert_eq!(t[rb as usize + i], bits(*x), "rest {i}");
        }
        assert_eq!(t[m as usize], bits([masks[0], masks[1], masks[2], masks[3]]), "masks 0-3");
        assert_eq!(t[m as usize + 1], [masks[4].to_bits(), masks[5].to_bits(), 0, 0], "masks 4-5, zero-padded");
        assert_eq!(t[a as usize], bits(refs[0]));
        assert_eq!(t[a as usize + 1], bits(refs[1]));
        assert_eq!(t.len(), a as usize + 2);
    }
}
