//! `TestHost`: the whole-packet paths (one light index for every lane, the occluding plane)
//! give the bits of the lane-by-lane formula.

use poxel_vm::host::LaneMask;
use poxel_vm::{Host, TestHost};

const N: usize = 64;

fn host() -> TestHost {
    TestHost::two_lights().with_occluder(0.5)
}

/// Positions around the lights, including one exactly at light 0 and non-finite values.
fn points(seed: u64) -> [[f32; N]; 3] {
    let mut s = seed;
    let mut p = [[0.0f32; N]; 3];
    for (i, lane) in (0..N).enumerate() {
        for c in p.iter_mut() {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            c[lane] = ((s >> 40) as f32 / (1u64 << 24) as f32 - 0.5) * 10.0;
        }
        match i {
            0 => [p[0][i], p[1][i], p[2][i]] = [1.0, 4.0, 2.0],
            1 => p[1][i] = f32::NAN,
            2 => p[0][i] = f32::INFINITY,
            3 => [p[0][i], p[1][i], p[2][i]] = [1.0 + 1e-7, 4.0, 2.0],
            _ => {}
        }
    }
    p
}

/// One light sample with outputs pre-filled with `fill`: (l, cl, dist, pdf) as bits.
fn sample(host: &mut TestHost, index: &[f32; N], p: &[[f32; N]; 3], fill: f32) -> Vec<u32> {
    let active = LaneMask::first(N);
    let n = [[0.0f32; N]; 3];
    let mut out = [[fill; N]; 8];
    let [l0, l1, l2, c0, c1, c2, d, pdf] = &mut out;
    host.light_sample(
        active,
        index,
        [&p[0], &p[1], &p[2]],
        [&n[0], &n[1], &n[2]],
        [l0, l1, l2],
        [c0, c1, c2],
        d,
        pdf,
    );
    out.iter().flatten().map(|x| x.to_bits()).collect()
}

/// Lane `i` sampled alone (a packet whose other lanes ask for a light that does not exist,
/// so only the lane-by-lane path can serve it).
fn lane_by_lane(index: f32, p: &[[f32; N]; 3], fill: f32) -> Vec<u32> {
    let mut out = vec![0u32; 8 * N];
    for i in 0..N {
        let mut idx = [1e9f32; N];
        idx[i] = index;
        let one = sample(&mut host(), &idx, p, fill);
        for k in 0..8 {
            out[k * N + i] = one[k * N + i];
        }
    }
    out
}

#[test]
fn one_light_for_the_packet_matches_lane_by_lane() {
    let p = points(5);
    for index in [0.0f32, 1.0, 1.5, -0.0, 2.0, f32::NAN] {
        let whole = sample(&mut host(), &[index; N], &p, 7.0);
        assert_eq!(whole, lane_by_lane(index, &p, 7.0), "light {index}");
    }
}

#[test]
fn mixed_light_indices_give_each_lane_its_light() {
    let p = points(9);
    let mut index = [0.0f32; N];
    for (i, x) in index.iter_mut().enumerate() {
        *x = [0.0, 1.0, 5.0, -0.0][i % 4];
    }
    let mixed = sample(&mut host(), &index, &p, 3.0);
    let zero = sample(&mut host(), &[0.0; N], &p, 3.0);
    let one = sample(&mut host(), &[1.0; N], &p, 3.0);
    for k in 0..7 {
        for i in 0..N {
            let want = match i % 4 {
                0 | 3 => zero[k * N + i],
                1 => one[k * N + i],
                _ => 3.0f32.to_bits(), // no light 5: the output is left alone
            };
            assert_eq!(mixed[k * N + i], want, "output {k}, lane {i}");
        }
    }
}

#[test]
fn visible_tests_the_plane_per_lane() {
    let p = points(3);
    let l = points(4);
    let dist: Vec<f32> = (0..N).map(|i| i as f32 * 0.1).collect();
    let mut h = host();
    let all = LaneMask::first(N);
    let out = h.visible(all, [&p[0], &p[1], &p[2]], [&l[0], &l[1], &l[2]], &dist);
    for i in 0..N {
        let end = p[1][i] + l[1][i] * dist[i];
        assert_eq!(
            out.contains(i),
            (p[1][i] - 0.5) * (end - 0.5) > 0.0,
            "lane {i}"
        );
    }
    assert!(!out.is_empty() && out != all);
    // Lanes outside `active` are not answered as visible.
    let odd: LaneMask = (0..N).filter(|i| i % 2 == 1).collect();
    let some = h.visible(odd, [&p[0], &p[1], &p[2]], [&l[0], &l[1], &l[2]], &dist);
    assert_eq!(some, out & odd);
    h.occluder_y = None;
    let out = h.visible(all, [&p[0], &p[1], &p[2]], [&l[0], &l[1], &l[2]], &dist);
    assert_eq!(out, all);
    assert_eq!(h.calls[1], 3);
}
