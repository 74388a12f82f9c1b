//! VM time per sample at each optimization level for every example material, and the fraction
//! of VM ops each level removes.
//!
//! `cargo bench --bench levels` prints a summary table first (median of repeated timed runs,
//! the numbers in `docs/optimizer.md`), then runs the criterion groups
//! `levels/<material>/O<n>` (throughput in samples).
//!
//! The materials are those of the example scenes (`examples/scenes/*.toml`), each distinct
//! one once, compiled from the source the renderer compiles (MTL materials of OBJ files
//! mapped to `mtl_material(…) >> mtl_illum(N)`, scene overrides applied) — but for the
//! material library (`material_library.toml`, 200 materials of one `open_pbr_surface`
//! graph), which has a summary of its own: per material, the generic program at O0 and at
//! O2 (without `specialize_params`) against the material's specialized O2 program, and the
//! compile time of the generic program and of each specialization.
//!
//! Each material is timed twice: with [`TestHost`] answering the service calls (point lights,
//! an occluding plane), and "VM only", where a [`Recorded`] host replays the answers TestHost
//! gave in a first run, so the host's own work drops out and what is left is the VM's time.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use poxel_compiler::Session;
use poxel_compiler::Value;
use poxel_optimizer::{split_on_param, Facts, Level, Options};
use poxel_renderer::prepare::{compile_material, generate, SceneSession};
use poxel_renderer::scene::source::mtl_source;
use poxel_renderer::scene::{self, MaterialSource};
use poxel_vm::host::{Host, LaneMask, Vec3Lanes, Vec3LanesMut};
use poxel_vm::{Packet, Services, TestHost, VerifiedProgram, Vm};
use std::collections::BTreeMap;
use std::hint::black_box;
use std::path::Path;
use std::time::Instant;

/// One distinct material of the example scenes, ready to compile.
struct Example {
    /// `scene/material` of its first use.
    name: String,
    /// The session of that scene.
    session: std::rc::Rc<SceneSession>,
    /// The name to compile in it.
    material: String,
    /// The scene's parameter overrides.
    overrides: Vec<(String, Value)>,
    /// How many scene materials share it.
    uses: usize,
}

/// Every distinct material of the example scenes, in scene and material order.
fn example_materials() -> Vec<Example> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/scenes");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .expect("examples/scenes")
        .map(|e| e.expect("a directory entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .filter(|p| p.file_name().is_some_and(|n| n != LIBRARY))
        .collect();
    files.sort();
    let mut by_source: BTreeMap<String, usize> = BTreeMap::new();
    let mut out: Vec<Example> = Vec::new();
    for file in files {
        let scene = scene::load(&file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        let session = SceneSession::new(&scene).unwrap_or_else(|e| panic!("{e}"));
        let session = std::rc::Rc::new(session);
        let stem = file.file_stem().unwrap().to_string_lossy().into_owned();
        for (i, spec) in scene.materials.iter().enumerate() {
            let source = match &spec.source {
                MaterialSource::Expr(e) => e.trim().to_string(),
                MaterialSource::Mtl(m) => mtl_source(m),
                MaterialSource::MaterialX { document, material } => {
                    format!("{}:{material}", scene.materialx[*document].path.display())
                }
            };
            let overrides = spec.overrides.clone();
            let key = format!("{source} {overrides:?}");
            if let Some(&i) = by_source.get(&key) {
                out[i].uses += 1;
                continue;
            }
            by_source.insert(key, out.len());
            let short = spec.name.rsplit(':').next().unwrap_or(&spec.name);
            out.push(Example {
                name: format!("{stem}/{short}"),
                session: session.clone(),
                material: session.material_name(i).to_string(),
                overrides,
                uses: 1,
            });
        }
    }
    out
}

const WIDTH: usize = 64;

/// The material library scene, summarized by [`library_summary`].
const LIBRARY: &str = "material_library.toml";

fn host() -> TestHost {
    TestHost::two_lights()
        .with_occluder(-5.0)
        .with_radiosity([0.1, 0.2, 0.3])
}

/// A host that first records the answers of [`TestHost`] (one entry per call, in call order)
/// and then replays them: a run costs the VM's work plus a copy per call.
struct Recorded {
    inner: TestHost,
    recording: bool,
    tape: Vec<Vec<f32>>,
    next: usize,
}

impl Recorded {
    fn new() -> Recorded {
        Recorded {
            inner: host(),
            recording: true,
            tape: Vec::new(),
            next: 0,
        }
    }

    /// Starts a replay of the recorded calls from the first.
    fn rewind(&mut self) {
        self.recording = false;
        self.next = 0;
    }

    /// Records what `call` writes to `outs`, or replays the next recorded answer into them.
    fn answer(
        &mut self,
        outs: &mut [&mut [f32]],
        call: impl FnOnce(&mut TestHost, &mut [&mut [f32]]),
    ) {
        if self.recording {
            call(&mut self.inner, outs);
            self.tape
                .push(outs.iter().flat_map(|o| o.iter().copied()).collect());
        } else {
            let mut at = 0;
            for o in outs.iter_mut() {
                let n = o.len();
                o.copy_from_slice(&self.tape[self.next][at..at + n]);
                at += n;
            }
        }
        self.next += 1;
    }
}

impl Host for Recorded {
    fn texture(
        &mut self,
        tex: u32,
        active: LaneMask,
        uv: [&[f32]; 2],
        w: &[f32],
        out: [&mut [f32]; 4],
    ) {
        let [r, g, b, a] = out;
        self.answer(&mut [r, g, b, a], |h, o| {
            let [r, g, b, a] = o else { unreachable!() };
            h.texture(tex, active, uv, w, [r, g, b, a])
        });
    }

    fn visible(&mut self, active: LaneMask, p: Vec3Lanes, l: Vec3Lanes, d: &[f32]) -> LaneMask {
        let out = if self.recording {
            let out = self.inner.visible(active, p, l, d);
            self.tape.push(vec![
                f32::from_bits(out.bits() as u32),
                f32::from_bits((out.bits() >> 32) as u32),
            ]);
            out
        } else {
            let t = &self.tape[self.next];
            LaneMask::from_bits(u64::from(t[0].to_bits()) | u64::from(t[1].to_bits()) << 32)
        };
        self.next += 1;
        out
    }

    fn trace(&mut self, active: LaneMask, o: Vec3Lanes, dir: Vec3Lanes, out: Vec3LanesMut) {
        let [x, y, z] = out;
        self.answer(&mut [x, y, z], |h, c| {
            let [x, y, z] = c else { unreachable!() };
            h.trace(active, o, dir, [x, y, z])
        });
    }

    fn radiosity(&mut self, active: LaneMask, p: Vec3Lanes, n: Vec3Lanes, out: Vec3LanesMut) {
        let [x, y, z] = out;
        self.answer(&mut [x, y, z], |h, c| {
            let [x, y, z] = c else { unreachable!() };
            h.radiosity(active, p, n, [x, y, z])
        });
    }

    fn light_count(&mut self) -> u32 {
        self.inner.light_count()
    }

    fn light_sample(
        &mut self,
        active: LaneMask,
        index: &[f32],
        p: Vec3Lanes,
        n: Vec3Lanes,
        l: Vec3LanesMut,
        cl: Vec3LanesMut,
        dist: &mut [f32],
        pdf: &mut [f32],
    ) {
        let ([lx, ly, lz], [r, g, b]) = (l, cl);
        self.answer(&mut [lx, ly, lz, r, g, b, dist, pdf], |h, o| {
            let [lx, ly, lz, r, g, b, d, pdf] = o else {
                unreachable!()
            };
            h.light_sample(active, index, p, n, [lx, ly, lz], [r, g, b], d, pdf)
        });
    }
}

fn options(level: Level) -> Options {
    Options {
        facts: Facts {
            light_count: Some(2),
            services: Some(Services(0x1f)),
            outputs: Some(vec!["C".to_string(), "opacity".to_string()]),
            // TestHost's `visible` is a plane test, cheaper than narrowing it.
            costly_visibility: false,
        },
        ..Options::level(level)
    }
}

/// A packet of plausible shading inputs (unit normals facing up, uv in [0,1]).
fn packet(p: &VerifiedProgram) -> Packet {
    let mut packet = Packet::new(p, WIDTH).unwrap();
    for lane in 0..WIDTH {
        let t = lane as f32 / WIDTH as f32;
        for f in &p.program().fields {
            let v: Vec<f32> = match f.name.as_str() {
                "N" | "Ng" => vec![0.1 * t, 1.0, 0.0],
                "I" => vec![0.0, 0.6, -0.8],
                "P" => vec![t, 0.0, 1.0 - t],
                "uv" => vec![t, 1.0 - t],
                _ => vec![0.5 + 0.1 * t; 3],
            };
            packet.set(f, lane, &v);
        }
    }
    packet
}

fn programs(e: &Example) -> Vec<(Level, VerifiedProgram, usize)> {
    [Level::O0, Level::O1, Level::O2, Level::O3]
        .into_iter()
        .map(|l| {
            let c = compile_material(e.session.session(), &e.material, &e.overrides, &options(l))
                .unwrap_or_else(|d| panic!("{}: {d}", e.name));
            let ops = c.program.program().code.len();
            (l, c.program, ops)
        })
        .collect()
}

/// Nanoseconds per sample: the median of 15 timed batches, with [`TestHost`] or (`vm_only`)
/// with a [`Recorded`] host. The packet is filled once and not rebound between runs, so every
/// run sees the same inputs (only `C` accumulates, which changes no timing).
fn ns_per_sample(p: &VerifiedProgram, vm_only: bool) -> f64 {
    ns_per_sample_on(Vm::new(), p, vm_only)
}

/// [`ns_per_sample`] on `vm` (as configured: dynamic branch skipping or not).
fn ns_per_sample_on(mut vm: Vm, p: &VerifiedProgram, vm_only: bool) -> f64 {
    let mut pk = packet(p);
    if vm_only {
        let mut h = Recorded::new();
        vm.run(p, &mut pk, &mut h);
        time_runs(|| {
            h.rewind();
            vm.run(p, black_box(&mut pk), &mut h);
        })
    } else {
        let mut h = host();
        time_runs(|| vm.run(p, black_box(&mut pk), &mut h))
    }
}

/// Nanoseconds per sample of `run` (one packet): the median of 15 batches of 200 runs.
fn time_runs(mut run: impl FnMut()) -> f64 {
    let mut times = Vec::new();
    for _ in 0..15 {
        let runs = 200;
        let start = Instant::now();
        for _ in 0..runs {
            run();
        }
        times.push(start.elapsed().as_secs_f64() / (runs * WIDTH) as f64 * 1e9);
    }
    times.sort_by(f64::total_cmp);
    times[times.len() / 2]
}

fn summary(examples: &[Example]) {
    println!(
        "| material | VM ops O0/O1/O2/O3 | ns/sample O0 | O1 | O2 | O3 | O0/O2 | VM only O0 | O2 | O0/O2 |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    let (mut speedups, mut vm_speedups, mut removed) = (Vec::new(), Vec::new(), Vec::new());
    for e in examples {
        let ps = programs(e);
        let name = if e.uses > 1 {
            format!("{} (×{})", e.name, e.uses)
        } else {
            e.name.clone()
        };
        let ns: Vec<f64> = ps.iter().map(|(_, p, _)| ns_per_sample(p, false)).collect();
        let vm_ns = [ns_per_sample(&ps[0].1, true), ns_per_sample(&ps[2].1, true)];
        let ops: Vec<String> = ps.iter().map(|(_, _, n)| n.to_string()).collect();
        speedups.push(ns[0] / ns[2]);
        vm_speedups.push(vm_ns[0] / vm_ns[1]);
        removed.push(1.0 - ps[2].2 as f64 / ps[0].2 as f64);
        println!(
            "| {name} | {} | {:.1} | {:.1} | {:.1} | {:.1} | {:.2}× | {:.1} | {:.1} | {:.2}× |",
            ops.join("/"),
            ns[0],
            ns[1],
            ns[2],
            ns[3],
            ns[0] / ns[2],
            vm_ns[0],
            vm_ns[1],
            vm_ns[0] / vm_ns[1],
        );
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    println!(
        "\nmean O0/O2 speed-up {:.2}× (VM only {:.2}×), mean fraction of VM ops removed at O2 {:.0}%",
        mean(&speedups),
        mean(&vm_speedups),
        100.0 * mean(&removed)
    );
}

/// Re-shading: the variant part of `split_on_param` per frame against the whole program.
fn reshade_summary() {
    let mut s = Session::new();
    s.add_source(
        "reshade.pxl",
        "shader tint(gain: float = 1.0) { C = C * gain + kd * (0.1 * gain); }\n\
         material m = mtl_material(kd: color(0.6, 0.5, 0.4), ks: color(0.3), ns: 60.0)\n\
             >> shadowed(lambert() >> blinn_phong()) >> tint();",
    )
    .unwrap();
    let o = options(Level::O2);
    let values = [Value::Float(1.0), Value::Float(2.0)];
    let split = split_on_param(&s, "m", &[], "gain", &values, &o).unwrap();
    let whole = compile_material(&s, "m", &[], &o).unwrap().program;
    let inv = generate(&split.invariant).unwrap();
    let var = generate(&split.variant).unwrap();
    // Fill the variant's cache fields from one run of the invariant part.
    let mut pi = packet(&inv);
    Vm::new().run(&inv, &mut pi, &mut host());
    let mut pv = packet(&var);
    for name in &split.cache_fields {
        if let (Some(a), Some(b)) = (inv.program().field(name), var.program().field(name)) {
            for lane in 0..WIDTH {
                let v = pi.get(a, lane);
                pv.set(b, lane, &v[..a.ty.components()]);
            }
        }
    }
    let (t_whole, t_var) = (ns_per_sample(&whole, false), ns_per_packet(&var, &mut pv));
    println!(
        "\nre-shading (--vary m.gain): whole program {} ops {t_whole:.1} ns/sample, variant part \
         {} ops {t_var:.1} ns/sample: {:.1}× per further frame",
        whole.program().code.len(),
        var.program().code.len(),
        t_whole / t_var
    );
}

/// Like [`ns_per_sample`] on a prepared packet (its cache fields filled).
fn ns_per_packet(p: &VerifiedProgram, pk: &mut Packet) -> f64 {
    let mut vm = Vm::new();
    let mut h = host();
    time_runs(|| vm.run(p, black_box(&mut *pk), &mut h))
}

/// The `open_pbr_surface` materials of the material library: ns/sample of the generic program
/// (O0, and O2 without `specialize_params`) and of each material's specialized O2 program,
/// and what compiling them costs.
fn library_summary() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("examples/scenes")
        .join(LIBRARY);
    let scene = scene::load(&path).unwrap_or_else(|e| panic!("{e}"));
    let session = SceneSession::new(&scene).unwrap_or_else(|e| panic!("{e}"));
    let generic_o2 = Options {
        disable: vec!["specialize_params".into()],
        ..options(Level::O2)
    };
    // The generic program as it was before the prologue, timed beside it.
    let generic_o2_without_prologue = Options {
        prologue: false,
        ..generic_o2.clone()
    };
    let (mut prologue_gain, mut over_prologue) = (Vec::new(), Vec::new());
    let mut prologue_ops = 0;
    let (mut over_o0, mut over_generic, mut vm_over_o0) = (Vec::new(), Vec::new(), Vec::new());
    let (mut static_over_o0, mut o3_over_o0) = (Vec::new(), Vec::new());
    let static_vm = || {
        let mut vm = Vm::new();
        vm.set_dynamic(false);
        vm
    };
    let (mut ops, mut specialize_seconds) = ([0usize; 3], 0.0);
    let mut generic_seconds = None;
    for (i, spec) in scene.materials.iter().enumerate() {
        let MaterialSource::Expr(e) = &spec.source else {
            continue;
        };
        if !e.contains("open_pbr_surface") {
            continue;
        }
        let name = session.material_name(i);
        let compile = |o: &Options| {
            let start = Instant::now();
            let c = compile_material(session.session(), name, &spec.overrides, o)
                .unwrap_or_else(|d| panic!("{}: {d}", spec.name));
            (c.program, start.elapsed().as_secs_f64())
        };
        let (o0, _) = compile(&options(Level::O0));
        let (g2, g2_seconds) = compile(&generic_o2);
        let (g2_old, _) = compile(&generic_o2_without_prologue);
        prologue_ops += g2.program().prologue.len();
        let (s2, s2_seconds) = compile(&options(Level::O2));
        let (s3, _) = compile(&options(Level::O3));
        generic_seconds.get_or_insert(g2_seconds);
        specialize_seconds += s2_seconds;
        for (k, p) in [&o0, &g2, &s2].into_iter().enumerate() {
            ops[k] += p.program().code.len();
        }
        let [t0, tg_old, tg, ts, t3] =
            [&o0, &g2_old, &g2, &s2, &s3].map(|p| ns_per_sample(p, false));
        prologue_gain.push(tg_old / tg);
        over_prologue.push(tg / ts);
        let [v0, vs] = [&o0, &s2].map(|p| ns_per_sample(p, true));
        if std::env::var_os("POXEL_LIBRARY_DETAIL").is_some() {
            println!(
                "{}: ops {}/{}/{} ns {t0:.1}/{tg:.1}/{ts:.1} O3 {t3:.1} VM only {v0:.1}/{vs:.1}; \
                 generic O2 without the prologue {tg_old:.1}",
                spec.name,
                o0.program().code.len(),
                g2.program().code.len(),
                s2.program().code.len()
            );
        }
        over_o0.push(t0 / ts);
        o3_over_o0.push(t0 / t3);
        over_generic.push(tg / ts);
        vm_over_o0.push(v0 / vs);
        static_over_o0.push(
            ns_per_sample_on(static_vm(), &o0, true) / ns_per_sample_on(static_vm(), &s2, true),
        );
    }
    let n = over_o0.len();
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let min = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
    println!(
        "\nmaterial library: {n} open_pbr_surface materials; VM ops per material (mean) \
         generic O0 {} / generic O2 {} / specialized O2 {}",
        ops[0] / n.max(1),
        ops[1] / n.max(1),
        ops[2] / n.max(1)
    );
    let max = |v: &[f64]| v.iter().copied().fold(0.0, f64::max);
    println!(
        "specialized O2 over generic O0: mean {:.2}× (min {:.2}×, max {:.2}×; VM only {:.2}×; \
         VM only without uniform-branch skipping {:.2}×); over generic O2: mean {:.2}× (min \
         {:.2}×); specialized O3 (approximations within the error budget) over generic O0: \
         mean {:.2}×",
        mean(&over_o0),
        min(&over_o0),
        max(&over_o0),
        mean(&vm_over_o0),
        mean(&static_over_o0),
        mean(&over_generic),
        min(&over_generic),
        mean(&o3_over_o0)
    );
    let median = |v: &[f64]| {
        let mut v = v.to_vec();
        v.sort_by(f64::total_cmp);
        v.get(v.len() / 2).copied().unwrap_or(0.0)
    };
    let four = |v: &[f64]| {
        format!(
            "mean {:.2}×, median {:.2}×, min {:.2}×, max {:.2}×",
            mean(v),
            median(v),
            min(v),
            max(v)
        )
    };
    println!(
        "prologue: {} ops per generic O2 program (mean) run once per parameter block; generic O2 \
         with it over generic O2 without: {}; specialized O2 over generic O2 with it: {}",
        prologue_ops / n.max(1),
        four(&prologue_gain),
        four(&over_prologue)
    );
    println!(
        "compile: the generic program {:.1} ms (once); one specialization {:.1} ms (mean), \
         {:.0} ms for all {n}",
        1e3 * generic_seconds.unwrap_or(0.0),
        1e3 * specialize_seconds / n.max(1) as f64,
        1e3 * specialize_seconds
    );
}

fn bench(c: &mut Criterion) {
    // `POXEL_LEVELS_ONLY=library`: the material library's summary alone.
    if std::env::var("POXEL_LEVELS_ONLY").is_ok_and(|v| v == "library") {
        library_summary();
        return;
    }
    let examples = example_materials();
    summary(&examples);
    library_summary();
    reshade_summary();
    for e in &examples {
        let mut g = c.benchmark_group(format!("levels/{}", e.name));
        g.throughput(Throughput::Elements(WIDTH as u64));
        g.sample_size(10);
        g.warm_up_time(std::time::Duration::from_millis(200));
        g.measurement_time(std::time::Duration::from_millis(600));
        for (level, p, _) in programs(e) {
            let mut vm = Vm::new();
            let mut h = host();
            let mut pk = packet(&p);
            g.bench_function(format!("{level:?}"), |b| {
                b.iter(|| vm.run(&p, black_box(&mut pk), &mut h))
            });
        }
        g.finish();
    }
}

/// Binding a parameter block to a packet of `open_pbr_surface`'s generic O2 program
/// (`bind/open_pbr_surface/…`): `bind_params` runs the prologue for the block on one lane and
/// fills the parameter and uniform registers of every lane; `bind` fills the constants, the
/// parameters and the uniform values computed once for the program's own block, and zeroes the
/// fields. Beside them, `bind_params` of the program without a prologue (parameters only).
fn bench_bind(c: &mut Criterion) {
    let mut session = Session::new();
    session
        .add_source("bind.pxl", "material m = open_pbr_surface();")
        .unwrap();
    let generic = Options {
        disable: vec!["specialize_params".into()],
        ..options(Level::O2)
    };
    let with = compile_material(&session, "m", &[], &generic)
        .unwrap()
        .program;
    let without = Options {
        prologue: false,
        ..generic.clone()
    };
    let without = compile_material(&session, "m", &[], &without)
        .unwrap()
        .program;
    let mut block = poxel_vm::ParamBlock::of(with.program());
    block.set(with.program(), "specular_ior", &[1.7]).unwrap();
    block
        .set(with.program(), "base_color", &[0.7, 0.4, 0.2])
        .unwrap();
    let old_block = poxel_vm::ParamBlock::of(without.program());
    let mut g = c.benchmark_group("bind/open_pbr_surface");
    let mut pk = Packet::new(&with, WIDTH).unwrap();
    g.bench_function(
        format!(
            "bind_params ({} prologue ops)",
            with.program().prologue.len()
        ),
        |b| b.iter(|| pk.bind_params(&with, black_box(&block)).unwrap()),
    );
    g.bench_function("bind", |b| b.iter(|| pk.bind(black_box(&with))));
    let mut pk = Packet::new(&without, WIDTH).unwrap();
    g.bench_function("bind_params without prologue", |b| {
        b.iter(|| pk.bind_params(&without, black_box(&old_block)).unwrap())
    });
    g.bench_function("bind without prologue", |b| {
        b.iter(|| pk.bind(black_box(&without)))
    });
    g.finish();
}

criterion_group!(benches, bench_bind, bench);
criterion_main!(benches);
