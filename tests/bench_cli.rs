//! `poxel bench` as a user calls it: its outputs written like `render`'s (checked before any
//! work, atomically, never through a link or into a FIFO), every input checked before the
//! reference is rendered, and the images it holds counted against the memory limit.

mod common;

use common::{mkfifo, poxel, stderr};
use std::path::Path;
use std::process::{Output, Stdio};
use std::time::{Duration, Instant};

/// A scratch directory with `scene.toml`: one quad, 8×8 pixels.
fn scratch() -> tempfile::TempDir {
    let dir = common::scratch();
    std::fs::write(
        dir.path().join("scene.toml"),
        "[render]\nsize = [8, 8]\nspp = 1\n\
         [camera]\nposition = [0.0, 0.0, -3.0]\nlook_at = [0.0, 0.0, 0.0]\nfov = 60.0\n\
         [materials.c]\nshader = \"checker(scale: 4.0) >> constant()\"\n\
         [[objects]]\ntype = \"quad\"\ncorner = [-2.0, -2.0, 0.0]\nedge_u = [4.0, 0.0, 0.0]\n\
         edge_v = [0.0, 4.0, 0.0]\nmaterial = \"c\"\n",
    )
    .unwrap();
    dir
}

/// `poxel bench scene.toml` in `dir` with a small, quick configuration (-O0, 1 spp, a
/// reference of 1 spp, unless `args` says otherwise or gives `--reference`) and `args`, killed
/// (and the test failed) if it has not finished within a minute: a command that blocks on a
/// FIFO would otherwise hang the test.
fn bench(dir: &Path, args: &[&str]) -> Output {
    let mut command = poxel(dir);
    command.args(["bench", "scene.toml", "--levels", "0"]);
    for flag in ["--spp", "--reference-spp"] {
        let given =
            args.contains(&flag) || (flag == "--reference-spp" && args.contains(&"--reference"));
        if !given {
            command.args([flag, "1"]);
        }
    }
    let child = command
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("poxel bench starts");
    finish_within_a_minute(child)
}

fn finish_within_a_minute(mut child: std::process::Child) -> Output {
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > Duration::from_secs(60) {
            child.kill().unwrap();
            panic!("poxel bench did not finish within a minute");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

/// True if the reference render was started (bench announces it on stderr first).
fn started(o: &Output) -> bool {
    stderr(o).contains("reference:")
}

#[test]
fn a_bench_writes_its_three_outputs() {
    let tmp = scratch();
    let o = bench(tmp.path(), &["--out", "out/a"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    for name in ["runs.csv", "runs.json", "time_error.svg"] {
        let text = std::fs::read_to_string(tmp.path().join("out/a").join(name)).unwrap();
        assert!(!text.is_empty(), "{name}");
    }
    let svg = std::fs::read_to_string(tmp.path().join("out/a/time_error.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
}

#[test]
fn a_budget_strategy_sets_the_o3_error_budget_runs_json_records_and_bad_ones_exit_2() {
    let tmp = scratch();
    let o = bench(
        tmp.path(),
        &[
            "--levels",
            "2,3",
            "--strategies",
            "budget:1e-3,default",
            "--out",
            "out",
        ],
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(tmp.path().join("out/runs.json")).unwrap())
            .unwrap();
    let budgets: Vec<(String, u64, serde_json::Value)> = json["runs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            (
                r["strategy"].as_str().unwrap().to_string(),
                r["level"].as_u64().unwrap(),
                r["error_budget"].clone(),
            )
        })
        .collect();
    let expected = [
        ("budget:1e-3", 0, serde_json::Value::Null),
        ("budget:1e-3", 2, serde_json::Value::Null),
        ("budget:1e-3", 3, serde_json::json!(1e-3)),
        ("default", 0, serde_json::Value::Null),
        ("default", 2, serde_json::Value::Null),
        ("default", 3, serde_json::json!(1e-5)),
    ]
    .map(|(s, l, b)| (s.to_string(), l, b));
    assert_eq!(budgets, expected);
    for bad in ["budget:2", "budget:nan", "budget:-1"] {
        let o = bench(tmp.path(), &["--strategies", bad, "--out", "bad"]);
        assert_eq!(o.status.code(), Some(2), "{bad}: {}", stderr(&o));
        assert!(stderr(&o).contains("error budget"), "{bad}: {}", stderr(&o));
        assert!(!started(&o), "{bad}: checked before the reference");
    }
}

#[test]
fn runs_json_names_the_version_commit_cpu_isa_threads_and_os() {
    let tmp = scratch();
    let o = bench(tmp.path(), &["--threads", "2", "--out", "out"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(tmp.path().join("out/runs.json")).unwrap())
            .unwrap();
    let run = &json["run"];
    assert_eq!(run["version"], env!("CARGO_PKG_VERSION"), "{run}");
    for key in ["commit", "cpu", "isa", "os", "arch"] {
        assert!(
            run[key].as_str().is_some_and(|s| !s.is_empty()),
            "{key}: {run}"
        );
    }
    assert_eq!(run["threads"], 2, "{run}");
}

#[test]
fn the_plot_replaces_a_link_and_a_fifo_is_refused_before_any_work() {
    let tmp = scratch();
    let dir = tmp.path();
    std::fs::create_dir(dir.join("out")).unwrap();
    std::fs::write(dir.join("victim.txt"), "precious").unwrap();
    std::os::unix::fs::symlink("../victim.txt", dir.join("out/time_error.svg")).unwrap();
    let o = bench(dir, &["--out", "out"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(
        std::fs::read_to_string(dir.join("victim.txt")).unwrap(),
        "precious"
    );
    let plot = dir.join("out/time_error.svg");
    assert!(std::fs::symlink_metadata(&plot).unwrap().is_file());
    assert!(std::fs::read_to_string(&plot).unwrap().starts_with("<svg"));

    std::fs::remove_file(&plot).unwrap();
    mkfifo(&plot);
    let o = bench(dir, &["--out", "out"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("time_error.svg: is not a regular file"),
        "{}",
        stderr(&o)
    );
    assert!(!started(&o), "{}", stderr(&o));
}

#[test]
fn an_unusable_output_directory_is_refused_before_the_reference_naming_it_once() {
    let tmp = scratch();
    let dir = tmp.path();
    std::fs::write(dir.join("file"), "").unwrap();
    let o = bench(dir, &["--out", "file/out"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let message = stderr(&o);
    assert!(
        message.contains("cannot create the output directory"),
        "{message}"
    );
    assert_eq!(message.matches("file/out").count(), 1, "{message}");
    assert!(!started(&o), "{message}");
    std::fs::create_dir_all(dir.join("out/runs.json")).unwrap();
    let o = bench(dir, &["--out", "out"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("runs.json: is a directory"),
        "{}",
        stderr(&o)
    );
    assert!(!started(&o), "{}", stderr(&o));
}

#[test]
fn every_sample_count_the_repeat_and_thread_counts_are_checked_before_the_reference() {
    let tmp = scratch();
    let dir = tmp.path();
    for (args, expect) in [
        (&["--spp", "1,65537"][..], "--spp 65537"),
        (&["--spp", "0"][..], "--spp 0"),
        (&["--reference-spp", "70000"][..], "--reference-spp 70000"),
        (&["--repeat", "4294967295"][..], "--repeat 4294967295"),
        (&["--repeat", "0"][..], "--repeat 0"),
        (&["--threads", "0"][..], "--threads must be at least 1"),
        (
            &["--threads", "100000"][..],
            "--threads 100000 is more than",
        ),
        (
            &["--size", "20000x8"][..],
            "image size 20000x8 is out of range",
        ),
    ] {
        let o = bench(dir, &[args, &["--out", "out"]].concat());
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(expect), "{args:?}: {}", stderr(&o));
        assert!(!started(&o), "{args:?}: {}", stderr(&o));
    }
    let o = bench(dir, &["--repeat", "100", "--out", "out"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
}

#[test]
fn the_images_held_are_counted_against_the_memory_limit_before_rendering() {
    let tmp = scratch();
    let dir = tmp.path();
    // Three images of 16384² pixels, 3 GiB each: refused with the estimate, not aborted.
    let o = bench(
        dir,
        &[
            "--size",
            "16384x16384",
            "--memory-limit",
            "4G",
            "--out",
            "out",
        ],
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let message = stderr(&o);
    assert!(
        message.contains("3 images of 268435456 pixels")
            && message.contains("more than the memory limit of 4.0 GiB"),
        "{message}"
    );
    assert!(!started(&o), "{message}");
    // The same limit takes a small frame.
    let o = bench(dir, &["--memory-limit", "4G", "--out", "out"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
}

/// Renders `scene.toml` in `dir` to `name` (1 spp, the scene's seed: the runs' own image).
fn render_reference(dir: &Path, name: &str, size: &str) {
    let o = common::run(poxel(dir).args([
        "render",
        "scene.toml",
        "--spp",
        "1",
        "--size",
        size,
        "-o",
        name,
    ]));
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn a_reference_file_is_measured_against_and_named_in_every_report() {
    let tmp = scratch();
    let dir = tmp.path();
    render_reference(dir, "ref.exr", "8x8");
    let o = bench(dir, &["--reference", "ref.exr", "--out", "out"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let table = common::text(&o.stdout);
    assert!(table.starts_with("reference: ref.exr\n"), "{table}");
    assert!(
        stderr(&o).contains("reference: ref.exr (8x8)"),
        "{}",
        stderr(&o)
    );
    // The same samples as the reference: no error at all.
    let csv = std::fs::read_to_string(dir.join("out/runs.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let row: Vec<&str> = lines.next().unwrap().split(',').collect();
    let column = |name: &str| row[header.iter().position(|h| *h == name).unwrap()];
    assert_eq!(column("rmse").parse::<f64>().unwrap(), 0.0, "{csv}");
    assert_eq!(column("max_abs").parse::<f64>().unwrap(), 0.0, "{csv}");
    assert_eq!(column("reference"), "ref.exr");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("out/runs.json")).unwrap()).unwrap();
    assert_eq!(json["reference"], serde_json::json!({ "file": "ref.exr" }));
    // A rendered reference is named by its samples.
    let o = bench(dir, &["--reference-spp", "2", "--out", "out"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(common::text(&o.stdout).starts_with("reference: -O0, 2 spp\n"));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("out/runs.json")).unwrap()).unwrap();
    assert_eq!(
        json["reference"],
        serde_json::json!({ "level": 0, "spp": 2 })
    );
}

#[test]
fn a_reference_of_another_size_or_not_an_exr_is_refused_before_any_render() {
    let tmp = scratch();
    let dir = tmp.path();
    render_reference(dir, "small.exr", "4x4");
    render_reference(dir, "ref.png", "8x8");
    std::fs::create_dir(dir.join("folder.exr")).unwrap();
    let nan = image::Rgb32FImage::from_fn(8, 8, |x, y| {
        image::Rgb(if (x, y) == (3, 5) {
            [0.5, f32::NAN, 0.5]
        } else {
            [0.5; 3]
        })
    });
    image::DynamicImage::ImageRgb32F(nan)
        .save(dir.join("nan.exr"))
        .unwrap();
    for (file, expect) in [
        (
            "small.exr",
            "--reference small.exr: the reference is 4x4 but the benchmark renders 8x8",
        ),
        ("missing.exr", "--reference missing.exr: No such file"),
        ("ref.png", "--reference ref.png: not an OpenEXR image"),
        ("folder.exr", "--reference folder.exr: not a regular file"),
        (
            "nan.exr",
            "--reference nan.exr: pixel (3, 5) is not finite (NaN)",
        ),
    ] {
        let o = bench(dir, &["--reference", file, "--out", "out"]);
        assert_eq!(o.status.code(), Some(2), "{file}: {}", stderr(&o));
        assert!(stderr(&o).contains(expect), "{file}: {}", stderr(&o));
        assert!(!started(&o), "{file}: {}", stderr(&o));
    }
    // The size the benchmark renders is what is compared.
    let o = bench(
        dir,
        &["--reference", "small.exr", "--size", "4x4", "--out", "out"],
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    // A file and a sample count for the reference contradict each other.
    let o = bench(
        dir,
        &[
            "--reference",
            "small.exr",
            "--reference-spp",
            "4",
            "--out",
            "out",
        ],
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("cannot be used with"), "{}", stderr(&o));
}
