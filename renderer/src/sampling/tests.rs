use super::*;

/// Sample `index` of `spp` of pixel `(x, y)`, seed 0.
fn camera(kind: SamplerKind, (x, y): (u32, u32), index: u32, spp: u32) -> RaySampler {
    RaySampler::camera(kind, (x, y), index, spp, 0)
}

/// A few dimension pairs of every kind, on the camera ray and deeper in the tree.
fn pairs(r: &RaySampler) -> Vec<[f32; 2]> {
    let bounce = r.child(Child::Spawn(0)).child(Child::Spawn(1));
    let [a, b, _] = r.shader_dimensions(0);
    let [c, d, _] = bounce.shader_dimensions(6);
    let [e, f, _] = r.light_point(0, 3);
    let [g, h, _] = bounce.child(Child::Behind).light_point(2, 65535);
    vec![
        r.pixel_offset(),
        [a, b],
        [c, d],
        [e, f],
        [g, h],
        [r.light_choice(1, 4), r.light_choice(1, 5)],
        [r.roulette(2), r.roulette(3)],
    ]
}

#[test]
fn names_parse_and_print() {
    for k in SamplerKind::ALL {
        assert_eq!(k.name().parse::<SamplerKind>(), Ok(k));
        assert_eq!(k.to_string(), k.name());
    }
    assert_eq!(SamplerKind::default(), SamplerKind::Sobol);
    let e = "halton".parse::<SamplerKind>().unwrap_err();
    assert!(
        e.to_string().contains("independent, stratified, sobol"),
        "{e}"
    );
}

#[test]
fn every_sampler_is_uniform_in_every_kind_of_dimension() {
    // 4096 pixels × 4 samples: the mean and variance of U(0, 1) within 4 standard errors
    // (σ/√n of the mean is 0.0023 for the 16384 numbers of one component).
    for kind in SamplerKind::ALL {
        let samplers: Vec<RaySampler> = (0..4096)
            .flat_map(|p| (0..4).map(move |s| camera(kind, (p % 64, p / 64), s, 4)))
            .collect();
        let table: Vec<Vec<[f32; 2]>> = samplers.iter().map(pairs).collect();
        for pair in 0..table[0].len() {
            for c in 0..2 {
                let xs: Vec<f64> = table.iter().map(|t| f64::from(t[pair][c])).collect();
                assert!(xs.iter().all(|x| (0.0..1.0).contains(x)));
                let n = xs.len() as f64;
                let mean = xs.iter().sum::<f64>() / n;
                let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n;
                assert!(
                    (mean - 0.5).abs() < 0.01,
                    "{kind} pair {pair}.{c}: mean {mean}"
                );
                // The variance of the estimate of 1/12 is about (1/80 - 1/144)/n.
                assert!(
                    (var - 1.0 / 12.0).abs() < 0.003,
                    "{kind} pair {pair}.{c}: var {var}"
                );
            }
        }
        // Components of one pair and different pairs are uncorrelated.
        let corr = |a: usize, ca: usize, b: usize, cb: usize| {
            let n = table.len() as f64;
            table
                .iter()
                .map(|t| (f64::from(t[a][ca]) - 0.5) * (f64::from(t[b][cb]) - 0.5))
                .sum::<f64>()
                / n
                * 12.0
        };
        for (a, ca, b, cb) in [(0, 0, 0, 1), (0, 0, 1, 0), (1, 0, 2, 0), (3, 1, 4, 1)] {
            let r = corr(a, ca, b, cb);
            assert!(
                r.abs() < 0.04,
                "{kind}: correlation {r} of {a}.{ca} and {b}.{cb}"
            );
        }
    }
}

#[test]
fn numbers_are_pure_functions_of_pixel_sample_seed_and_dimension() {
    for kind in SamplerKind::ALL {
        let a = camera(kind, (3, 4), 5, 16);
        assert_eq!(pairs(&a), pairs(&camera(kind, (3, 4), 5, 16)));
        assert_ne!(pairs(&a), pairs(&camera(kind, (4, 3), 5, 16)));
        assert_ne!(pairs(&a), pairs(&camera(kind, (3, 4), 6, 16)));
        assert_ne!(
            pairs(&a),
            pairs(&RaySampler::camera(kind, (3, 4), 5, 16, 7))
        );
        // One dimension asked twice is one number; overlapping queries agree.
        assert_eq!(a.shader_dimensions(3), a.shader_dimensions(3));
        assert_eq!(a.shader_dimensions(3)[1], a.shader_dimensions(4)[0]);
        assert_eq!(a.shader_dimensions(4)[2], a.shader_dimensions(6)[0]);
        assert_eq!(
            a.shader_dimensions(u32::MAX)[0],
            a.shader_dimensions(u32::MAX - 1)[1]
        );
        // A child's dimensions are its own: not its parent's, not its siblings'.
        let kids = [
            a,
            a.child(Child::Spawn(0)),
            a.child(Child::Spawn(1)),
            a.child(Child::Behind),
            a.child(Child::Spawn(0)).child(Child::Spawn(0)),
        ];
        for (i, p) in kids.iter().enumerate() {
            for q in &kids[i + 1..] {
                assert_ne!(p.shader_dimensions(0), q.shader_dimensions(0), "{kind}");
                assert_ne!(p.light_point(0, 0), q.light_point(0, 0), "{kind}");
            }
        }
        // Light points differ per light and per call.
        assert_ne!(a.light_point(0, 0), a.light_point(0, 1));
        assert_ne!(a.light_point(0, 0), a.light_point(1, 0));
        assert_ne!(a.light_choice(0, 0), a.light_choice(1, 0));
    }
}

/// True if the points put exactly one point in every elementary interval of area
/// `1/points.len()` (a power of two): every `2^a × 2^(m−a)` grid.
fn is_02_net(points: &[[f32; 2]]) -> bool {
    let m = points.len().trailing_zeros();
    assert_eq!(points.len(), 1 << m);
    (0..=m).all(|a| {
        let (nx, ny) = (1u32 << a, 1u32 << (m - a));
        let mut seen = vec![false; points.len()];
        points.iter().all(|&[u, v]| {
            let cell = (v * ny as f32) as usize * nx as usize + (u * nx as f32) as usize;
            !std::mem::replace(&mut seen[cell], true)
        })
    })
}

#[test]
fn sobol_puts_one_point_per_pixel_in_every_elementary_interval_of_every_pair() {
    for m in 0..=10 {
        let spp = 1u32 << m;
        for pixel in [(0, 0), (17, 3), (255, 255)] {
            let samples: Vec<Vec<[f32; 2]>> = (0..spp)
                .map(|s| pairs(&camera(SamplerKind::Sobol, pixel, s, spp)))
                .collect();
            for pair in 0..samples[0].len() {
                let points: Vec<[f32; 2]> = samples.iter().map(|p| p[pair]).collect();
                assert!(
                    is_02_net(&points),
                    "spp {spp}, pixel {pixel:?}, pair {pair}"
                );
            }
        }
    }
}

#[test]
fn sobol_stratifies_every_power_of_two_prefix() {
    // Progressive: the first 2^k of 64 samples are a net too (the shuffle keeps blocks).
    let samples: Vec<Vec<[f32; 2]>> = (0..64)
        .map(|s| pairs(&camera(SamplerKind::Sobol, (5, 9), s, 64)))
        .collect();
    for k in 0..=6 {
        for pair in 0..samples[0].len() {
            let points: Vec<[f32; 2]> = samples[..1 << k].iter().map(|p| p[pair]).collect();
            assert!(is_02_net(&points), "prefix {}, pair {pair}", 1 << k);
        }
    }
}

#[test]
fn stratified_puts_one_point_in_every_stratum_of_every_pair() {
    for spp in [1, 2, 7, 8, 12, 16, 64, 100] {
        let nx = stratified::columns(spp);
        let ny = spp / nx;
        assert_eq!(nx * ny, spp);
        for pixel in [(0, 0), (9, 2)] {
            let samples: Vec<Vec<[f32; 2]>> = (0..spp)
                .map(|s| pairs(&camera(SamplerKind::Stratified, pixel, s, spp)))
                .collect();
            for pair in 0..samples[0].len() {
                let mut seen = vec![false; spp as usize];
                for p in &samples {
                    let [u, v] = p[pair];
                    let cell = (v * ny as f32) as usize * nx as usize + (u * nx as f32) as usize;
                    assert!(
                        !std::mem::replace(&mut seen[cell], true),
                        "spp {spp} pair {pair}"
                    );
                }
            }
            // Different pairs visit the strata in different orders.
            let order = |pair: usize| -> Vec<u32> {
                samples
                    .iter()
                    .map(|p| (p[pair][0] * nx as f32) as u32 + nx * (p[pair][1] * ny as f32) as u32)
                    .collect()
            };
            if spp >= 8 {
                assert_ne!(order(1), order(2), "spp {spp}");
            }
        }
    }
    assert_eq!(stratified::columns(16), 4);
    assert_eq!(stratified::columns(8), 2);
    assert_eq!(stratified::columns(7), 1);
}

#[test]
fn permutations_are_permutations() {
    for n in [1, 2, 3, 5, 16, 17, 1000, 4096] {
        for seed in [0, 1, 0xdead_beef] {
            let mut seen = vec![false; n as usize];
            for i in 0..n {
                let j = stratified::permute(i, n, seed);
                assert!(!std::mem::replace(&mut seen[j as usize], true));
            }
        }
    }
}

#[test]
fn the_generator_matrices_are_sobols() {
    assert_eq!(
        GENERATORS[1][..6],
        [
            0x8000_0000,
            0xc000_0000,
            0xa000_0000,
            0xf000_0000,
            0x8800_0000,
            0xcc00_0000
        ]
    );
    for i in [0, 1, 2, 3, 77, 1 << 20, u32::MAX] {
        assert_eq!(sobol::sobol(i, 0), i.reverse_bits());
    }
    // The byte tables are the matrix in reversed order.
    let mut x = 1u32;
    for _ in 0..10_000 {
        x = x.wrapping_mul(0x9e37_79b9).wrapping_add(0x7f4a_7c15);
        assert_eq!(
            sobol::reversed_sobol1(x.reverse_bits()),
            sobol::sobol(x, 1).reverse_bits()
        );
    }
    // The first 2^m points of the unscrambled pair are a (0, m, 2)-net.
    let points: Vec<[f32; 2]> = (0..1024)
        .map(|i| [unit(sobol::sobol(i, 0)), unit(sobol::sobol(i, 1))])
        .collect();
    assert!(is_02_net(&points));
}

#[test]
fn the_fast_sobol_pair_is_the_scrambled_sobol_point_of_the_shuffled_index() {
    let mut key = 7u64;
    for index in (0..4096).chain([u32::MAX - 1, u32::MAX, 1 << 31]) {
        key = mix64(key.wrapping_add(index as u64));
        let shuffled = sobol::owen_scramble(index, key as u32);
        let seed_v = (key.wrapping_mul(0xd1b5_4a32_d192_ed03) >> 32) as u32;
        assert_eq!(
            sobol::pair(key, index.reverse_bits()),
            [
                sobol::owen_scramble(sobol::sobol(shuffled, 0), (key >> 32) as u32),
                sobol::owen_scramble(sobol::sobol(shuffled, 1), seed_v),
            ],
            "index {index}"
        );
    }
}

#[test]
fn the_first_number_alone_is_the_pairs_first() {
    let mut key = 11u64;
    for index in (0..4096).chain([u32::MAX - 1, u32::MAX, 1 << 31]) {
        key = mix64(key.wrapping_add(index as u64));
        let reversed = index.reverse_bits();
        assert_eq!(
            sobol::first(key, reversed),
            sobol::pair(key, reversed)[0],
            "index {index}"
        );
    }
}

#[test]
fn owen_scrambling_maps_aligned_intervals_onto_aligned_intervals() {
    for seed in [0, 1, 0x1234_5678, u32::MAX] {
        for bits in 1..=8 {
            let size = 1u32 << (32 - bits);
            let mut image = std::collections::HashSet::new();
            for cell in 0..1u32 << bits {
                // Two points of one interval land in one interval of the same size.
                let a = sobol::owen_scramble(cell * size, seed) / size;
                let b = sobol::owen_scramble(cell * size + (size - 1), seed) / size;
                assert_eq!(a, b);
                image.insert(a);
            }
            assert_eq!(image.len(), 1 << bits);
        }
    }
}

#[test]
fn light_calls_start_where_the_index_does_not_grow() {
    let mut calls = LightCalls::default();
    let seq: Vec<u32> = [0, 1, 2, 0, 1, 0, 0, 5].map(|l| calls.call_of(l)).to_vec();
    assert_eq!(seq, [0, 0, 0, 1, 1, 2, 3, 3]);
}
