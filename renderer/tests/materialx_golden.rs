//! `poxel bake` checked against MaterialX itself: every node graph output of the documents in
//! materialx/tests/golden/ is baked with [`poxel_renderer::bake::bake`] at its golden's size and
//! compared per pixel with the golden MaterialX's own GLSL implementation rendered
//! (tools/materialx_goldens.py made them; this test needs no Python). A pixel passes when
//! `|poxel − MaterialX| ≤ 1e-4 + 1e-4·|MaterialX|` in each channel (the alpha of a `color4`
//! or `vector4` output included).

use poxel_optimizer::{Level, Options};
use poxel_renderer::bake::bake;
use poxel_renderer::SceneError;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The tolerance: absolute, and relative to the golden value.
const ABSOLUTE: f32 = 1e-4;
const RELATIVE: f32 = 1e-4;

/// The noise categories, which another branch is adding: until then their outputs are
/// skipped, saying so, when (and only when) the importer reports them unsupported.
const NOISE: &[&str] = &[
    "noise2d",
    "noise3d",
    "fractal2d",
    "fractal3d",
    "cellnoise2d",
    "cellnoise3d",
    "worleynoise2d",
    "worleynoise3d",
];

fn golden_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../materialx/tests/golden")
}

/// A golden image: every output's pixels, row by row from the top, as RGBA (alpha NaN
/// where the output has none).
struct Golden {
    width: usize,
    height: usize,
    outputs: BTreeMap<String, Vec<[f32; 4]>>,
}

/// Reads `NAME.exr`: channels `GRAPH/OUTPUT.R`, `.G`, `.B` (and `.A` for a four-component
/// output), float32.
fn read_golden(path: &Path) -> Golden {
    use exr::prelude::*;
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_file(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let layer = image.layer_data;
    let (width, height) = (layer.size.width(), layer.size.height());
    let mut outputs: BTreeMap<String, Vec<[f32; 4]>> = BTreeMap::new();
    let mut with_alpha = std::collections::BTreeSet::new();
    for channel in &layer.channel_data.list {
        let name = channel.name.to_string();
        let (output, c) = name.rsplit_once('.').unwrap_or_else(|| {
            panic!("{}: channel `{name}` is not OUTPUT.R/G/B/A", path.display())
        });
        let c = match c {
            "R" => 0,
            "G" => 1,
            "B" => 2,
            "A" => {
                with_alpha.insert(output.to_string());
                3
            }
            _ => panic!("{}: channel `{name}` is not OUTPUT.R/G/B/A", path.display()),
        };
        let FlatSamples::F32(samples) = &channel.sample_data else {
            panic!("{}: channel `{name}` is not float32", path.display());
        };
        let pixels = outputs
            .entry(output.to_string())
            .or_insert_with(|| vec![[f32::NAN; 4]; width * height]);
        for (p, &s) in pixels.iter_mut().zip(samples) {
            p[c] = s;
        }
    }
    for (output, pixels) in &outputs {
        let n = if with_alpha.contains(output) { 4 } else { 3 };
        assert!(
            pixels.iter().all(|p| p[..n].iter().all(|v| !v.is_nan())),
            "{}: `{output}` lacks a channel or holds NaN",
            path.display()
        );
    }
    Golden {
        width,
        height,
        outputs,
    }
}

/// Every node graph output of the document, as `GRAPH/OUTPUT`, in document order.
fn document_outputs(path: &Path) -> Vec<String> {
    let doc = poxel_materialx::Document::load(path).unwrap_or_else(|e| panic!("{e}"));
    let mut outputs = Vec::new();
    for graph in doc.children(doc.root()) {
        let g = doc.get(graph);
        if g.category != "nodegraph" {
            continue;
        }
        for o in doc.children(graph) {
            if doc.get(o).category == "output" {
                outputs.push(format!("{}/{}", g.name, doc.get(o).name));
            }
        }
    }
    outputs
}

/// Whether `e` is the importer reporting noise nodes, and only those, unsupported.
fn only_noise_unsupported(e: &SceneError) -> bool {
    let SceneError::MaterialX(poxel_materialx::ImportError::Unsupported { problems }) = e else {
        return false;
    };
    problems.iter().all(|p| {
        NOISE.iter().any(|n| {
            p.message.starts_with(&format!("`{n}` (")) && p.message.contains("not supported")
        })
    })
}

/// One channel of one pixel's comparison.
#[derive(Clone, Debug)]
struct Entry {
    output: String,
    pixel: (usize, usize),
    /// RGBA (alpha NaN where the output has none).
    poxel: [f32; 4],
    materialx: [f32; 4],
    /// The output's channels: 3, or 4 with alpha.
    channels: usize,
    /// |diff| over its tolerance: above 1 fails.
    excess: f32,
    diff: f32,
}

fn excess(poxel: f32, materialx: f32) -> (f32, f32) {
    let diff = (poxel - materialx).abs();
    let tolerance = ABSOLUTE + RELATIVE * materialx.abs();
    // A NaN where MaterialX has a number (or the reverse) fails; both NaN would agree, but
    // the goldens hold none.
    let e = if diff.is_nan() {
        f32::INFINITY
    } else {
        diff / tolerance
    };
    (e, diff)
}

/// Bakes every output of golden document `name` and compares it with MaterialX's pixels;
/// with `noise_may_be_missing`, outputs the importer cannot translate only because of the
/// noise nodes are skipped (and said so).
fn check(name: &str, noise_may_be_missing: bool) {
    let dir = golden_dir();
    let document = dir.join(format!("{name}.mtlx"));
    let golden = read_golden(&dir.join(format!("{name}.exr")));
    let outputs = document_outputs(&document);
    let in_document: std::collections::BTreeSet<_> = outputs.iter().cloned().collect();
    let in_golden: std::collections::BTreeSet<_> = golden.outputs.keys().cloned().collect();
    assert_eq!(
        in_document, in_golden,
        "{name}.mtlx and {name}.exr name different outputs: regenerate the goldens (tools/materialx_goldens.py)"
    );
    let options = Options {
        level: Level::O2,
        ..Options::default()
    };
    let size = (golden.width as u32, golden.height as u32);
    let mut worst: Option<Entry> = None;
    let mut failures = Vec::new();
    let mut skipped = Vec::new();
    for output in &outputs {
        let baked = match bake(&document, output, size, &options, Default::default()) {
            Ok(b) => b,
            Err(e) if noise_may_be_missing && only_noise_unsupported(&e) => {
                skipped.push(output.clone());
                continue;
            }
            Err(e) => panic!("{name}.mtlx: `{output}` does not bake: {e}"),
        };
        let want = &golden.outputs[output];
        assert_eq!(baked.pixels.len(), want.len());
        let golden_alpha = !want[0][3].is_nan();
        assert_eq!(
            baked.alpha.is_some(),
            golden_alpha,
            "{name}.mtlx: `{output}`: poxel bakes {} alpha, MaterialX's golden has {}",
            if baked.alpha.is_some() { "an" } else { "no" },
            if golden_alpha { "one" } else { "none" }
        );
        let channels = if golden_alpha { 4 } else { 3 };
        for (i, (rgb, want)) in baked.pixels.iter().zip(want).enumerate() {
            let alpha = baked.alpha.as_ref().map_or(f32::NAN, |a| a[i]);
            let got = [rgb[0], rgb[1], rgb[2], alpha];
            for c in 0..channels {
                let (e, diff) = excess(got[c], want[c]);
                let entry = || Entry {
                    output: output.clone(),
                    pixel: (i % golden.width, i / golden.width),
                    poxel: got,
                    materialx: *want,
                    channels,
                    excess: e,
                    diff,
                };
                if worst.as_ref().is_none_or(|w| e > w.excess) {
                    worst = Some(entry());
                }
                if e > 1.0 {
                    failures.push(entry());
                    break;
                }
            }
        }
    }
    if !skipped.is_empty() {
        println!(
            "{name}.mtlx: SKIPPED {} of {} outputs, the importer reports their noise nodes unsupported: {}",
            skipped.len(),
            outputs.len(),
            skipped.join(", ")
        );
    }
    if let Some(w) = &worst {
        println!(
            "{name}.mtlx: {} outputs, worst `{}` pixel {:?}: poxel {:?}, MaterialX {:?}, |diff| {:e} ({:.3} of the tolerance)",
            outputs.len() - skipped.len(),
            w.output,
            w.pixel,
            &w.poxel[..w.channels],
            &w.materialx[..w.channels],
            w.diff,
            w.excess
        );
    }
    if !failures.is_empty() {
        let mut by_output: BTreeMap<&str, (usize, &Entry)> = BTreeMap::new();
        for f in &failures {
            let e = by_output.entry(&f.output).or_insert((0, f));
            e.0 += 1;
        }
        let report: Vec<String> = by_output
            .iter()
            .map(|(output, (n, f))| {
                format!(
                    "  `{output}`: {n} pixels, first {:?}: poxel {:?}, MaterialX {:?}",
                    f.pixel,
                    &f.poxel[..f.channels],
                    &f.materialx[..f.channels]
                )
            })
            .collect();
        panic!(
            "{name}.mtlx: {} pixels differ from MaterialX by more than {ABSOLUTE:e} + {RELATIVE:e}·|value|:\n{}",
            failures.len(),
            report.join("\n")
        );
    }
}

macro_rules! golden_tests {
    ($($name:ident),* $(,)?) => {
        $(
            #[test]
            fn $name() {
                check(stringify!($name), false);
            }
        )*
        const CHECKED: &[&str] = &[$(stringify!($name)),*, "noise"];
    };
}

golden_tests!(
    math,
    conditional,
    channel,
    colour,
    place2d,
    shapes,
    vector,
    four,
    four_composite
);

#[test]
fn noise() {
    check("noise", true);
}

/// Every document in the golden directory is checked by one of the tests above.
#[test]
fn every_golden_document_is_checked() {
    let mut found: Vec<String> = std::fs::read_dir(golden_dir())
        .unwrap()
        .filter_map(|e| {
            let name = e.unwrap().file_name().into_string().unwrap();
            name.strip_suffix(".mtlx").map(str::to_string)
        })
        .collect();
    found.sort();
    let mut checked: Vec<String> = CHECKED.iter().map(|s| s.to_string()).collect();
    checked.sort();
    assert_eq!(found, checked);
}
