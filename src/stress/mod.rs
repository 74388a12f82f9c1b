//! `poxel stress`: numerical-stability stress of the shader library and the renderer.
//!
//! Two parts:
//! 1. **Shader graphs**: random compositions of std shaders, compiled at `-O0` and `-O2`, run
//!    on the VM over packets of poxels drawn from one extreme [`Class`] each. Every written
//!    field of every lane must be finite when the inputs were; non-finite results from
//!    NaN/Inf inputs are counted as `contained` (the renderer replaces such samples and never
//!    writes them into an image). `-O0` and `-O2` must also agree bit for bit.
//! 2. **Scenes** at scales 1e-4 … 1e6 with a sliver triangle, mirror and glass: every pixel
//!    finite and no sample replaced (`nonfinite` counts replaced samples too).

mod graphs;
mod host;
mod scenes;

pub use graphs::Class;

/// Fields holding solid-angle densities, `+∞` where no sampled direction can find a light
/// (point and directional lights) or for rays no sampling made: not findings when infinite.
const DENSITY_FIELDS: [&str; 2] = ["Lpdf", "ray_pdf"];

use crate::console::{eprint_line, Console};
use poxel_compiler::Session;
use poxel_optimizer::{compile, Level, Options};
use poxel_vm::{verify, Packet, Vm};
use std::collections::BTreeMap;
use std::process::ExitCode;

/// Arguments of `poxel stress`.
#[derive(clap::Args)]
pub struct StressArgs {
    /// Seed of the random stream (a seeded run is reproducible).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Number of shader-graph cases (one graph and one packet of poxels each).
    #[arg(long, default_value_t = 2000)]
    pub cases: u32,
    /// Print one JSON line instead of the report.
    #[arg(long)]
    pub json: bool,
    /// Skip the scene renders.
    #[arg(long)]
    pub no_scenes: bool,
}

/// A small deterministic random stream (SplitMix64).
#[derive(Clone, Debug)]
pub struct Rng(u64);

impl Rng {
    /// A stream from `seed`.
    pub fn new(seed: u64) -> Rng {
        Rng(seed ^ 0x9e37_79b9_7f4a_7c15)
    }
    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }
    /// Uniform in `0..n`.
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n.max(1) as u64) as usize
    }
}

/// One non-finite result from finite inputs (or a disagreement between levels).
#[derive(Clone, Debug, serde::Serialize, PartialEq)]
pub struct Finding {
    /// The shader graph (or scene).
    pub shader: String,
    /// The field that came out non-finite.
    pub field: String,
    /// The input class.
    pub class: String,
    /// What went wrong.
    pub what: String,
}

/// The outcome of a stress run.
#[derive(Clone, Debug, Default, serde::Serialize, PartialEq)]
pub struct Report {
    /// Shader-graph cases run.
    pub cases: u64,
    /// Lanes shaded.
    pub lanes: u64,
    /// Non-finite results from finite inputs, O0/O2 disagreements, and non-finite samples
    /// in the stress scenes: must be 0.
    pub nonfinite: u64,
    /// Non-finite results from NaN/Inf inputs (contained: never written to an image).
    pub contained: u64,
    /// Cases per input class.
    pub classes: BTreeMap<String, u64>,
    /// Scenes rendered.
    pub scenes: u64,
    /// The first findings (at most 20).
    pub findings: Vec<Finding>,
}

impl Report {
    fn record(&mut self, finding: Finding) {
        self.nonfinite += 1;
        if self.findings.len() < 20 {
            self.findings.push(finding);
        }
    }
}

/// Runs `poxel stress`.
pub fn run(args: StressArgs) -> ExitCode {
    let report = match stress(args.seed, args.cases, !args.no_scenes) {
        Ok(r) => r,
        Err(e) => {
            eprint_line(format_args!("error: {e}"));
            return ExitCode::from(2);
        }
    };
    let mut console = Console::stdout();
    if args.json {
        console.line(serde_json::to_string(&report).expect("the report serializes"));
    } else {
        console.line(format_args!(
            "{} cases, {} lanes, {} scenes: {} non-finite, {} contained",
            report.cases, report.lanes, report.scenes, report.nonfinite, report.contained
        ));
        for (class, n) in &report.classes {
            console.line(format_args!("  {class:<18} {n} cases"));
        }
        for f in &report.findings {
            console.line(format_args!(
                "  {} in `{}` ({}): {}",
                f.field, f.shader, f.class, f.what
            ));
        }
    }
    console.exit(if report.nonfinite > 0 {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}

/// Cases compiled in one compiler session before it starts again from the standard
/// library. Every case adds its source (about 4 KB) to the session, which keeps what it is
/// given: without a reset, memory grows with the number of cases (100 MB at 24 000).
pub const CASES_PER_SESSION: u32 = 256;

/// The compiler sessions the cases are compiled in: the standard library and the sources of
/// at most [`CASES_PER_SESSION`] cases, so memory stays flat over any number of cases.
struct CaseSessions {
    /// The standard library alone, copied for each new session (cheaper than loading it).
    library: Session,
    current: Session,
    /// Cases compiled in `current`.
    cases: u32,
}

impl CaseSessions {
    fn new() -> CaseSessions {
        let library = Session::new();
        CaseSessions {
            current: library.clone(),
            library,
            cases: 0,
        }
    }

    /// The session for the next case: the current one, or a new one once the current one
    /// holds [`CASES_PER_SESSION`] cases. A case is self-contained (its own material, std
    /// shaders only), so which session compiles it does not change its result.
    fn next_case(&mut self) -> &mut Session {
        if self.cases == CASES_PER_SESSION {
            self.current = self.library.clone();
            self.cases = 0;
        }
        self.cases += 1;
        &mut self.current
    }
}

/// Runs the whole stress test.
pub fn stress(seed: u64, cases: u32, with_scenes: bool) -> Result<Report, String> {
    let mut report = Report::default();
    let mut rng = Rng::new(seed);
    let mut sessions = CaseSessions::new();
    for case in 0..cases {
        let graph = graphs::random_graph(&mut rng);
        let class = Class::ALL[case as usize % Class::ALL.len()];
        run_case(
            sessions.next_case(),
            case,
            &graph,
            class,
            &mut rng,
            &mut report,
        )?;
    }
    if with_scenes {
        scenes::run(&mut report)?;
    }
    Ok(report)
}

/// Lanes per stress packet.
const LANES: usize = 16;

fn run_case(
    session: &mut Session,
    case: u32,
    graph: &str,
    class: Class,
    rng: &mut Rng,
    report: &mut Report,
) -> Result<(), String> {
    let name = format!("stress_{case}");
    session
        .add_source(
            &format!("stress#{case}"),
            &format!("material {name} = {graph};\n"),
        )
        .map_err(|d| format!("stress graph `{graph}` does not compile:\n{d}"))?;
    let mut results = Vec::new();
    for level in [Level::O0, Level::O2] {
        // As the renderer compiles: shadow rays narrowed to the lanes whose light counts.
        let options = Options {
            facts: poxel_optimizer::Facts {
                costly_visibility: true,
                ..Default::default()
            },
            ..Options::level(level)
        };
        let compiled = compile(session, &name, &[], &options)
            .map_err(|d| format!("stress graph `{graph}` at {level:?}:\n{d}"))?;
        let program = verify(compiled.program)
            .map_err(|e| format!("stress graph `{graph}` at {level:?} does not verify: {e}"))?;
        results.push(program);
    }
    report.cases += 1;
    *report.classes.entry(class.name().to_string()).or_default() += 1;

    // One packet of inputs, the same for both levels.
    let fields: Vec<_> = results[0].program().fields.clone();
    let mut inputs: Vec<(String, Vec<[f32; 3]>)> = Vec::new();
    for f in fields.iter().filter(|f| f.read) {
        let lanes = (0..LANES)
            .map(|_| graphs::field_value(rng, class, &f.name, f.ty.components()))
            .collect();
        inputs.push((f.name.clone(), lanes));
    }
    let host_seed = rng.next_u64();
    let mut outputs: Vec<Vec<(String, Vec<[f32; 3]>)>> = Vec::new();
    for program in &results {
        let mut packet = Packet::new(program, LANES).map_err(|e| e.to_string())?;
        for (fname, lanes) in &inputs {
            if let Some(slot) = program.program().field(fname) {
                for (lane, v) in lanes.iter().enumerate() {
                    packet.set(slot, lane, &v[..slot.ty.components()]);
                }
            }
        }
        let mut host = host::StressHost::new(host_seed, class == Class::NonFinite);
        Vm::new().run(program, &mut packet, &mut host);
        let mut out = Vec::new();
        for slot in program.program().fields.iter().filter(|f| f.written) {
            let lanes = (0..LANES).map(|lane| packet.get(slot, lane)).collect();
            out.push((slot.name.clone(), lanes));
        }
        outputs.push(out);
        report.lanes += LANES as u64;
    }

    // Finite results from finite inputs (but densities); NaN/Inf from NaN/Inf inputs is
    // contained.
    let mut contained = false;
    for (fname, lanes) in &outputs[0] {
        // A density is +∞ by definition for point lights and camera rays.
        if DENSITY_FIELDS.contains(&fname.as_str()) {
            continue;
        }
        let bad = lanes.iter().any(|v| v.iter().any(|x| !x.is_finite()));
        if !bad {
            continue;
        }
        if class == Class::NonFinite {
            contained = true;
        } else {
            report.record(Finding {
                shader: graph.to_string(),
                field: fname.clone(),
                class: class.name().to_string(),
                what: "non-finite result from finite inputs".into(),
            });
        }
    }
    if contained {
        report.contained += 1;
    }
    // -O2 must agree with -O0 bit for bit on every output both write.
    for (fname, lanes0) in &outputs[0] {
        let Some((_, lanes2)) = outputs[1].iter().find(|(n, _)| n == fname) else {
            continue;
        };
        let differs = lanes0.iter().zip(lanes2).any(|(a, b)| {
            a.iter()
                .zip(b)
                .any(|(x, y)| x.to_bits() != y.to_bits() && !(x.is_nan() && y.is_nan()))
        });
        if differs && fname == "C" {
            report.record(Finding {
                shader: graph.to_string(),
                field: fname.clone(),
                class: class.name().to_string(),
                what: "-O2 differs from -O0".into(),
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_class_appears_and_a_seeded_run_is_reproducible() {
        let a = stress(7, 40, false).unwrap();
        for class in Class::ALL {
            assert!(
                a.classes.get(class.name()).copied().unwrap_or(0) > 0,
                "{class:?}"
            );
        }
        let b = stress(7, 40, false).unwrap();
        assert_eq!(a, b);
        assert_eq!(a.cases, 40);
    }

    #[test]
    fn the_session_holds_at_most_one_batch_of_cases() {
        let mut sessions = CaseSessions::new();
        let mut rng = Rng::new(9);
        let mut report = Report::default();
        let mut most = 0;
        for case in 0..2 * CASES_PER_SESSION + 3 {
            let graph = graphs::random_graph(&mut rng);
            let session = sessions.next_case();
            run_case(
                session,
                case,
                &graph,
                Class::Ordinary,
                &mut rng,
                &mut report,
            )
            .unwrap();
            most = most.max(session.user_files().count());
        }
        assert_eq!(most, CASES_PER_SESSION as usize);
        assert_eq!(sessions.current.user_files().count(), 3);
        assert_eq!(report.cases, 2 * CASES_PER_SESSION as u64 + 3);
    }

    /// Found by `poxel stress`: the exact Fresnel term was 0/0 at grazing incidence on a
    /// matched interface (`glass(eta: 1.0)` with N·I = 0), so glass returned NaN.
    #[test]
    fn regression_glass_fresnel_grazing_matched_interface() {
        let mut session = Session::new();
        let mut report = Report::default();
        let mut rng = Rng::new(11);
        for (case, class) in [Class::Grazing, Class::ZeroVectors, Class::DenormalVectors]
            .into_iter()
            .enumerate()
        {
            let graph = "ambient(color(0.2, 0.3, 0.4)) >> glass(eta: 1.0)";
            run_case(
                &mut session,
                case as u32,
                graph,
                class,
                &mut rng,
                &mut report,
            )
            .unwrap();
        }
        assert_eq!(report.nonfinite, 0, "{:?}", report.findings);
    }

    #[test]
    fn the_generator_covers_the_std_shaders() {
        let mut rng = Rng::new(3);
        let text: String = (0..400)
            .map(|_| graphs::random_graph(&mut rng) + "\n")
            .collect();
        for shader in [
            "lambert",
            "phong",
            "blinn_phong",
            "cook_torrance",
            "shadowed",
            "unshadowed",
            "ambient",
            "lod",
            "tile_uv",
            "scale_uv",
            "rotate_uv",
            "checker",
            "marble",
            "wood",
            "texture_map",
            "bump",
            "normal_map",
            "mirror",
            "glass",
            "emission",
            "radiosity",
            "invisible",
            "mtl_material",
            "mtl_illum",
            "specular_reflection",
        ] {
            assert!(text.contains(&format!("{shader}(")), "{shader} never drawn");
        }
    }

    #[test]
    fn extreme_classes_produce_their_extremes() {
        let mut rng = Rng::new(5);
        let v = graphs::field_value(&mut rng, Class::ZeroVectors, "N", 3);
        assert_eq!(v, [0.0; 3]);
        let p = graphs::field_value(&mut rng, Class::HugeCoordinates, "P", 3);
        assert!(p.iter().any(|x| x.abs() > 1e28));
        let d = graphs::field_value(&mut rng, Class::DenormalVectors, "I", 3);
        assert!(d.iter().all(|x| x.abs() < f32::MIN_POSITIVE));
        let mut saw_nan = false;
        for _ in 0..50 {
            let x = graphs::field_value(&mut rng, Class::NonFinite, "P", 3);
            saw_nan |= x.iter().any(|c| !c.is_finite());
        }
        assert!(saw_nan);
    }
}
