//! Gradient noise and fbm: range, continuity, lattice zeros, determinism, extreme coordinates,
//! and bit-identity of scalar, lane, SSE2 and AVX2 versions.

use poxel_vm::noise::{self, LATTICE_PERIOD};

struct Rng(u64);
impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    fn uniform(&mut self, lo: f32, hi: f32) -> f32 {
        let unit = (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32;
        lo + (hi - lo) * unit
    }
    fn point(&mut self, r: f32) -> [f32; 3] {
        [
            self.uniform(-r, r),
            self.uniform(-r, r),
            self.uniform(-r, r),
        ]
    }
}

/// Largest |noise| seen per dimension count; the documented range (docs/math.md) comes from here.
fn max_abs(dims: usize, samples: usize) -> f32 {
    let mut rng = Rng(dims as u64);
    (0..samples)
        .map(|_| noise::noise(rng.point(50.0), dims).abs())
        .fold(0.0, f32::max)
}

#[test]
fn range_is_about_unit() {
    for (dims, bound) in [(1, 1.0), (2, 1.0), (3, 1.04)] {
        let m = max_abs(dims, 400_000);
        println!("noise {dims}-D: max |n| = {m}");
        assert!(m <= bound, "{dims}-D max {m}");
        // A real gradient noise fills most of its range.
        assert!(m >= 0.6, "{dims}-D max only {m}");
    }
}

#[test]
fn hill_climbed_maximum_stays_in_range() {
    // Random search misses the extremes; climbing |n| from many starts finds them. 1-D and 2-D
    // reach exactly 1 in exact arithmetic; allow rounding.
    for (dims, bound) in [(1, 1.000001), (2, 1.000001), (3, 1.04)] {
        let mut rng = Rng(90 + dims as u64);
        let mut best = 0.0f32;
        for _ in 0..3000 {
            let mut p = rng.point(100.0);
            let mut v = noise::noise(p, dims).abs();
            let mut step = 0.05f32;
            while step > 1e-4 {
                let mut improved = false;
                for d in 0..dims {
                    for sign in [-1.0f32, 1.0] {
                        let mut q = p;
                        q[d] += sign * step;
                        let w = noise::noise(q, dims).abs();
                        if w > v {
                            (v, p, improved) = (w, q, true);
                        }
                    }
                }
                if !improved {
                    step *= 0.5;
                }
            }
            best = best.max(v);
        }
        println!("noise {dims}-D: hill-climbed max |n| = {best}");
        assert!(best <= bound, "{dims}-D reaches {best}");
    }
}

#[test]
fn statistics_look_like_noise() {
    for dims in 1..=3 {
        let mut rng = Rng(40 + dims as u64);
        let n = 100_000;
        let values: Vec<f32> = (0..n)
            .map(|_| noise::noise(rng.point(1000.0), dims))
            .collect();
        let mean = values.iter().map(|&v| v as f64).sum::<f64>() / n as f64;
        let var = values
            .iter()
            .map(|&v| (v as f64 - mean).powi(2))
            .sum::<f64>()
            / n as f64;
        println!("noise {dims}-D: mean {mean:.4}, std {:.4}", var.sqrt());
        assert!(mean.abs() < 0.01, "{dims}-D mean {mean}");
        assert!(
            var.sqrt() > 0.1 && var.sqrt() < 0.5,
            "{dims}-D std {}",
            var.sqrt()
        );
        // Cells that share no lattice corner are uncorrelated: compare values two steps apart.
        let mut corr = 0.0f64;
        for _ in 0..20_000 {
            let p = rng.point(1000.0);
            let q = [p[0] + 2.0, p[1], p[2]];
            corr += noise::noise(p, dims) as f64 * noise::noise(q, dims) as f64;
        }
        let corr = corr / 20_000.0 / var;
        assert!(
            corr.abs() < 0.05,
            "{dims}-D correlation two cells apart {corr}"
        );
    }
}

#[test]
fn zero_on_the_lattice() {
    let mut rng = Rng(3);
    for _ in 0..1000 {
        let p = [
            (rng.next_u64() % 2001) as f32 - 1000.0,
            (rng.next_u64() % 2001) as f32 - 1000.0,
            (rng.next_u64() % 2001) as f32 - 1000.0,
        ];
        for dims in 1..=3 {
            assert_eq!(noise::noise(p, dims), 0.0, "{p:?} {dims}-D");
        }
    }
}

#[test]
fn continuous_across_cells() {
    // Lipschitz check: steps of 1e-3 never change the value by more than slope·step, in
    // particular across cell boundaries.
    let step = 1e-3f32;
    for dims in 1..=3 {
        let mut rng = Rng(60 + dims as u64);
        let mut steepest = 0.0f32;
        for i in 0..50_000 {
            let mut p = rng.point(100.0);
            let axis = i % dims;
            if i % 2 == 0 {
                // Straddle an integer.
                p[axis] = p[axis].round() - step / 2.0;
            }
            let mut q = p;
            q[axis] += step;
            let d = (noise::noise(q, dims) - noise::noise(p, dims)).abs() / (q[axis] - p[axis]);
            steepest = steepest.max(d);
        }
        println!("noise {dims}-D: steepest slope {steepest}");
        assert!(steepest < 4.0, "{dims}-D slope {steepest}");
    }
}

#[test]
fn finite_for_extreme_coordinates() {
    let extremes = [
        0.0,
        -0.0,
        1e-40,
        0.5,
        -0.5,
        1e7,
        -1e7,
        4194303.5,
        1e30,
        -1e30,
        f32::MAX,
        -f32::MAX,
        f32::INFINITY,
        -f32::INFINITY,
    ];
    for &x in &extremes {
        for &y in &extremes {
            for dims in 1..=3 {
                let n = noise::noise([x, y, 0.25], dims);
                assert!(
                    n.is_finite() && n.abs() <= 1.04,
                    "noise({x}, {y}) {dims}-D = {n}"
                );
                let f = noise::fbm([x, y, 0.25], dims, 16.0);
                assert!(
                    f.is_finite() && f.abs() <= 1.04,
                    "fbm({x}, {y}) {dims}-D = {f}"
                );
            }
        }
    }
    assert!(noise::noise([f32::NAN, 0.5, 0.5], 3).is_nan());
}

#[test]
fn periodic_with_the_lattice_period() {
    let mut rng = Rng(8);
    for _ in 0..1000 {
        // Multiples of 1/2 stay exact when shifted by the period (ulp 0.5 at 2^22).
        let p = [
            (rng.next_u64() % 200) as f32 * 0.5 - 50.0,
            (rng.next_u64() % 200) as f32 * 0.5 - 50.0,
            0.75,
        ];
        let q = [p[0] + LATTICE_PERIOD, p[1] - LATTICE_PERIOD, p[2]];
        for dims in 1..=3 {
            assert_eq!(noise::noise(p, dims), noise::noise(q, dims), "{p:?}");
        }
    }
}

#[test]
fn fbm_octave_semantics() {
    let mut rng = Rng(12);
    for _ in 0..2000 {
        let p = rng.point(20.0);
        for dims in 1..=3 {
            assert_eq!(noise::fbm(p, dims, 0.0).to_bits(), 0);
            assert_eq!(noise::fbm(p, dims, -3.0).to_bits(), 0);
            assert_eq!(noise::fbm(p, dims, f32::NAN).to_bits(), 0);
            assert_eq!(noise::fbm(p, dims, 1.0), 0.5 * noise::noise(p, dims));
            let two = 0.5 * noise::noise(p, dims)
                + 0.25 * noise::noise([p[0] * 2.0, p[1] * 2.0, p[2] * 2.0], dims);
            assert_eq!(noise::fbm(p, dims, 2.0), two);
            assert_eq!(noise::fbm(p, dims, 2.9), two, "octaves are truncated");
            assert_eq!(noise::fbm(p, dims, 16.0), noise::fbm(p, dims, 40.0));
            assert!(noise::fbm(p, dims, 8.0).abs() <= 1.04);
        }
    }
}

const LANES: usize = 64;

fn noise_baseline(p: &[[f32; LANES]; 3], dims: usize, out: &mut [f32; LANES]) {
    noise::noise_lanes([&p[0], &p[1], &p[2]], dims, out)
}
fn fbm_baseline(p: &[[f32; LANES]; 3], dims: usize, o: &[f32; LANES], out: &mut [f32; LANES]) {
    noise::fbm_lanes([&p[0], &p[1], &p[2]], dims, o, out)
}

/// # Safety
/// The CPU must support AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn noise_avx2(p: &[[f32; LANES]; 3], dims: usize, out: &mut [f32; LANES]) {
    noise::noise_lanes([&p[0], &p[1], &p[2]], dims, out)
}

/// # Safety
/// The CPU must support AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn fbm_avx2(p: &[[f32; LANES]; 3], dims: usize, o: &[f32; LANES], out: &mut [f32; LANES]) {
    noise::fbm_lanes([&p[0], &p[1], &p[2]], dims, o, out)
}

#[test]
fn lanes_match_scalar_and_avx2_matches_baseline() {
    #[cfg(target_arch = "x86_64")]
    let avx2 = is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma");
    let mut rng = Rng(77);
    for packet in 0..300 {
        let mut p = [[0.0f32; LANES]; 3];
        let mut octaves = [0.0f32; LANES];
        for lane in 0..LANES {
            let r = if packet % 3 == 0 { 1e6 } else { 30.0 };
            let q = rng.point(r);
            for d in 0..3 {
                p[d][lane] = q[d];
            }
            octaves[lane] = rng.uniform(-2.0, 18.0);
        }
        for dims in 1..=3 {
            let (mut n, mut f) = ([0.0f32; LANES], [0.0f32; LANES]);
            noise_baseline(&p, dims, &mut n);
            fbm_baseline(&p, dims, &octaves, &mut f);
            for lane in 0..LANES {
                let q = [p[0][lane], p[1][lane], p[2][lane]];
                assert_eq!(n[lane].to_bits(), noise::noise(q, dims).to_bits());
                assert_eq!(
                    f[lane].to_bits(),
                    noise::fbm(q, dims, octaves[lane]).to_bits()
                );
            }
            #[cfg(target_arch = "x86_64")]
            if avx2 {
                let (mut n2, mut f2) = ([0.0f32; LANES], [0.0f32; LANES]);
                // Safety: AVX2 and FMA were detected above.
                unsafe {
                    noise_avx2(&p, dims, &mut n2);
                    fbm_avx2(&p, dims, &octaves, &mut f2);
                }
                for lane in 0..LANES {
                    assert_eq!(n2[lane].to_bits(), n[lane].to_bits(), "noise AVX2");
                    assert_eq!(f2[lane].to_bits(), f[lane].to_bits(), "fbm AVX2");
                }
            }
        }
    }
}

#[test]
#[ignore = "prints rough ns per 64-lane call (SSE2 baseline and AVX2) to check vectorization; asserts nothing"]
fn print_noise_timings() {
    let mut rng = Rng(2);
    let points: Vec<[f32; 3]> = (0..LANES).map(|_| rng.point(100.0)).collect();
    let p: [[f32; LANES]; 3] = std::array::from_fn(|d| std::array::from_fn(|lane| points[lane][d]));
    let octaves = [4.0f32; LANES];
    let time = |f: &mut dyn FnMut()| {
        let reps = 20_000;
        (0..5)
            .map(|_| {
                let start = std::time::Instant::now();
                for _ in 0..reps {
                    f();
                }
                start.elapsed().as_nanos() as f64 / reps as f64
            })
            .fold(f64::INFINITY, f64::min)
    };
    let mut out = [0.0f32; LANES];
    for dims in 1..=3 {
        let base = time(&mut || noise_baseline(std::hint::black_box(&p), dims, &mut out));
        let fbm = time(&mut || fbm_baseline(std::hint::black_box(&p), dims, &octaves, &mut out));
        #[cfg(target_arch = "x86_64")]
        if is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma") {
            // Safety: AVX2 and FMA were detected just above.
            let wide =
                time(&mut || unsafe { noise_avx2(std::hint::black_box(&p), dims, &mut out) });
            // Safety: as above.
            let wide_fbm = time(&mut || unsafe {
                fbm_avx2(std::hint::black_box(&p), dims, &octaves, &mut out)
            });
            println!("noise {dims}-D: SSE2 {base:.0} ns, AVX2 {wide:.0} ns; fbm 4 octaves: SSE2 {fbm:.0} ns, AVX2 {wide_fbm:.0} ns (per 64 lanes)");
        }
    }
    std::hint::black_box(out);
}
