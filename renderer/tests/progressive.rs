//! Progressive rendering: an image that reached N samples in passes has the bits of a render
//! of N samples (Sobol and independent, whole frames and bands, one and two threads); the
//! stratified sampler is refused; a stop flag ends a progressive render after its finished
//! passes and an ordinary render with an error; the sums are held against the memory limit.
//! Where a render stops is made deterministic with pass limits and with a flag set from the
//! pass callback, never by timing.

mod common;

use common::*;
use poxel_optimizer::Level;
use poxel_renderer::budget::{Limits, PROGRAM_BYTES};
use poxel_renderer::frame::progressive::{check_time_limit, pass_samples, MAX_PASS_SAMPLES};
use poxel_renderer::frame::{Ended, Passes, StopFlag};
use poxel_renderer::sampling::SamplerKind;
use poxel_renderer::{scene, RenderOptions, Renderer, SceneError};
use std::sync::{Arc, Mutex};

fn cornell(sampler: SamplerKind) -> Renderer {
    let mut r = prepare(example("cornell_box.toml"), Level::O0);
    r.sampler = sampler;
    r
}

fn passes(max: u32) -> Passes {
    Passes {
        max_passes: Some(max),
        ..Passes::default()
    }
}

#[test]
fn passes_double_the_samples_up_to_a_cap() {
    let mut reached = 0;
    let mut sizes = Vec::new();
    while reached < 300 {
        let n = pass_samples(reached, 300);
        sizes.push(n);
        reached += n;
    }
    assert_eq!(reached, 300);
    assert_eq!(&sizes[..8], &[1, 1, 2, 4, 8, 16, 32, 64]);
    assert!(sizes[8..].iter().all(|&n| n <= MAX_PASS_SAMPLES));
    assert_eq!(pass_samples(0, 1), 1);
    assert_eq!(pass_samples(5, 6), 1);
}

#[test]
fn a_progressive_image_of_n_samples_has_the_bits_of_a_render_of_n() {
    for sampler in [SamplerKind::Sobol, SamplerKind::Independent] {
        let r = cornell(sampler);
        for (k, n) in [(1, 1), (2, 2), (3, 4), (5, 16)] {
            let p = r
                .render_progressive(&small((40, 30), 64), &passes(k))
                .unwrap();
            assert_eq!(p.reached.samples, n, "{sampler}");
            assert_eq!(p.reached.passes, k);
            assert_eq!(p.reached.ended, Ended::PassLimit);
            assert_eq!(p.stats.progressive.as_ref(), Some(&p.reached));
            let (film, _) = r.render(&small((40, 30), n)).unwrap();
            assert_eq!(bits(&p.film), bits(&film), "{sampler}, {n} samples");
            assert_eq!(
                p.film.encode(poxel_renderer::film::Format::Exr).unwrap(),
                film.encode(poxel_renderer::film::Format::Exr).unwrap()
            );
        }
        // All samples, the last pass cut to what is left (1, 1, 2, 2).
        let p = r
            .render_progressive(&small((40, 30), 6), &Passes::default())
            .unwrap();
        assert_eq!((p.reached.samples, p.reached.passes), (6, 4));
        assert_eq!(p.reached.ended, Ended::AllSamples);
        assert_eq!(
            bits(&p.film),
            bits(&r.render(&small((40, 30), 6)).unwrap().0)
        );
    }
}

#[test]
fn progressive_bands_and_thread_counts_give_the_same_bits() {
    let r = cornell(SamplerKind::Sobol);
    let full = r.render(&small((37, 29), 4)).unwrap().0;
    for threads in [1, 2] {
        for tile in [None, Some((1, 3))] {
            let opts = RenderOptions {
                threads: Some(threads),
                tile,
                ..small((37, 29), 4)
            };
            let p = r.render_progressive(&opts, &Passes::default()).unwrap();
            assert_eq!(p.reached.samples, 4);
            assert_eq!((p.film.y0, p.film.tile), (r.plan(&opts).unwrap().y0, tile));
            for y in p.film.y0..p.film.y0 + p.film.rows {
                for x in 0..37 {
                    assert_eq!(
                        p.film.get(x, y).map(f32::to_bits),
                        full.get(x, y).map(f32::to_bits),
                        "{threads} threads, {tile:?}, pixel {x},{y}"
                    );
                }
            }
        }
    }
}

#[test]
fn the_stratified_sampler_is_refused() {
    let r = cornell(SamplerKind::Stratified);
    let e = r
        .render_progressive(&small((8, 8), 4), &Passes::default())
        .unwrap_err();
    let message = e.to_string();
    assert!(matches!(e, SceneError::Invalid { .. }), "{message}");
    assert!(
        message.contains("sobol") && message.contains("independent"),
        "{message}"
    );
}

#[test]
fn a_stop_drops_the_pass_in_flight_and_keeps_the_passes_before() {
    let r = cornell(SamplerKind::Sobol);
    let stop = StopFlag::new();
    let seen = Arc::new(Mutex::new(Vec::new()));
    let (flag, log) = (stop.clone(), seen.clone());
    let passes = Passes {
        on_pass: Some(Box::new(move |p| {
            log.lock().unwrap().push(p.samples);
            if p.passes == 3 {
                flag.stop();
            }
        })),
        ..Passes::default()
    };
    let opts = RenderOptions {
        stop: Some(stop),
        ..small((40, 30), 64)
    };
    let p = r.render_progressive(&opts, &passes).unwrap();
    assert_eq!(p.reached.ended, Ended::Stopped);
    assert_eq!((p.reached.samples, p.reached.passes), (4, 3));
    assert_eq!(*seen.lock().unwrap(), vec![1, 2, 4]);
    assert_eq!(
        bits(&p.film),
        bits(&r.render(&small((40, 30), 4)).unwrap().0)
    );
}

#[test]
fn a_render_stopped_before_it_has_an_image_says_so() {
    let r = cornell(SamplerKind::Sobol);
    let stop = StopFlag::new();
    stop.stop();
    let opts = RenderOptions {
        stop: Some(stop),
        ..small((40, 30), 4)
    };
    let e = r.render_progressive(&opts, &Passes::default()).unwrap_err();
    assert!(matches!(e, SceneError::Stopped { .. }), "{e}");
    // A render of all samples at once has no smaller complete image.
    let e = r.render(&opts).unwrap_err();
    assert!(matches!(e, SceneError::Stopped { .. }), "{e}");
    let e = r.render_rows(&opts, |_, _| Ok(())).unwrap_err();
    assert!(matches!(e, SceneError::Stopped { .. }), "{e}");
}

#[test]
fn the_sums_are_held_against_the_memory_limit() {
    let text = std::fs::read_to_string(examples_dir().join("cornell_box.toml")).unwrap();
    let path = examples_dir().join("cornell_box.toml");
    let s = scene::load_str_with(
        &path,
        &text,
        Limits::with_memory(PROGRAM_BYTES + (64 << 20)),
    )
    .unwrap();
    let r = prepare(s, Level::O0);
    // 2048 × 2048 pixels: 96 MiB of sums, more than the 64 MiB left.
    let e = r
        .render_progressive(&small((2048, 2048), 1), &Passes::default())
        .unwrap_err();
    let message = e.to_string();
    assert!(matches!(e, SceneError::MemoryLimit { .. }), "{message}");
    assert!(
        message.contains("sample sums of a progressive render"),
        "{message}"
    );
}

#[test]
fn time_limits_are_checked() {
    for bad in [
        0.0,
        -1.0,
        f64::NAN,
        f64::INFINITY,
        1e300,
        31.0 * 24.0 * 3600.0,
    ] {
        assert!(check_time_limit(bad).is_err(), "{bad}");
    }
    assert_eq!(check_time_limit(2.5).unwrap().as_millis(), 2500);
    assert!(check_time_limit(30.0 * 24.0 * 3600.0).is_ok());
    let r = cornell(SamplerKind::Sobol);
    let e = r
        .render_progressive(
            &small((8, 8), 4),
            &Passes {
                max_passes: Some(0),
                ..Passes::default()
            },
        )
        .unwrap_err();
    assert!(e.to_string().contains("at least one pass"), "{e}");
}

#[test]
fn a_time_limit_ends_a_render_with_whole_passes() {
    // Far more samples than a tiny limit allows: the render ends on the limit, with at least
    // the first pass, and its image is that of the samples reached (whatever they are).
    let r = cornell(SamplerKind::Sobol);
    let p = r
        .render_progressive(
            &small((24, 24), 4096),
            &Passes {
                time_limit: Some(std::time::Duration::from_millis(200)),
                ..Passes::default()
            },
        )
        .unwrap();
    assert_eq!(p.reached.ended, Ended::TimeLimit);
    assert!(p.reached.samples >= 1 && p.reached.samples < 4096);
    assert_eq!(p.reached.time_limit, Some(0.2));
    let n = p.reached.samples;
    assert_eq!(
        bits(&p.film),
        bits(&r.render(&small((24, 24), n)).unwrap().0)
    );
}
