//! The `poxel` binary end to end: output paths checked before work, exit statuses, `--vary`
//! frames, bands and `merge`, signals and failed writes.

mod common;

use common::{examples, poxel, run, stderr};
use std::path::Path;
use std::process::{Command, Stdio};

/// A scratch directory with `scene.toml`: a quad textured with `tex_1.png` and a quad whose
/// checker colour `c.a` can be varied.
fn scratch() -> tempfile::TempDir {
    let dir = common::scratch();
    std::fs::copy(
        examples().join("bullet_textured/checker_blue.png"),
        dir.path().join("tex_1.png"),
    )
    .unwrap();
    std::fs::write(
        dir.path().join("scene.toml"),
        "[render]\nsize = [32, 24]\nspp = 1\n\
         [camera]\nposition = [0.0, 0.0, -3.0]\nlook_at = [0.0, 0.0, 0.0]\nfov = 60.0\n\
         [materials.t]\nshader = \"texture_map(\\\"tex_1.png\\\") >> constant()\"\n\
         [materials.c]\nshader = \"checker(scale: 4.0, a: color(0.5)) >> constant()\"\n\
         [[objects]]\ntype = \"quad\"\ncorner = [0.0, -2.0, 0.0]\nedge_u = [2.0, 0.0, 0.0]\n\
         edge_v = [0.0, 4.0, 0.0]\nmaterial = \"t\"\n\
         [[objects]]\ntype = \"quad\"\ncorner = [-2.0, -2.0, 0.0]\nedge_u = [2.0, 0.0, 0.0]\n\
         edge_v = [0.0, 4.0, 0.0]\nmaterial = \"c\"\n",
    )
    .unwrap();
    dir
}

/// Hidden temporary files in `dir`.
fn temporaries(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.') && n.ends_with(".tmp"))
        .collect()
}

#[test]
fn the_readme_render_command_makes_its_output_directory() {
    let dir = common::scratch();
    let o = run(poxel(dir.path())
        .arg("render")
        .arg(examples().join("cornell_box.toml"))
        .args(["--size", "24x16", "--spp", "1", "-o", "out/cornell.png"]));
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(dir.path().join("out/cornell.png").is_file());
}

#[test]
fn the_sampler_flag_overrides_the_scene_and_unknown_samplers_exit_2() {
    let dir = scratch();
    let render = |sampler: &str, out: &str| {
        run(poxel(dir.path())
            .args(["render", "scene.toml", "--spp", "4", "-o", out])
            .args(["--sampler", sampler]))
    };
    let o = render("halton", "h.png");
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("halton"), "{}", stderr(&o));
    assert!(!dir.path().join("h.png").exists());
    for sampler in ["independent", "stratified", "sobol"] {
        let o = render(sampler, &format!("{sampler}.png"));
        assert!(o.status.success(), "{sampler}: {}", stderr(&o));
    }
    // The scene's default is sobol; the flag picks the numbers (pixel positions differ).
    let o = run(poxel(dir.path()).args(["render", "scene.toml", "--spp", "4", "-o", "d.png"]));
    assert!(o.status.success(), "{}", stderr(&o));
    let read = |name: &str| std::fs::read(dir.path().join(name)).unwrap();
    assert_eq!(read("d.png"), read("sobol.png"));
    assert_ne!(read("independent.png"), read("sobol.png"));
}

#[test]
fn bad_outputs_exit_2_before_any_work_and_no_input_is_overwritten() {
    let dir = scratch();
    let d = dir.path();
    std::fs::create_dir(d.join("dir.png")).unwrap();
    std::fs::create_dir(d.join("sub")).unwrap();
    std::fs::write(d.join("file"), "x").unwrap();
    std::fs::copy(d.join("scene.toml"), d.join("scene.png")).unwrap();
    std::os::unix::fs::symlink(d.join("tex_1.png"), d.join("link.png")).unwrap();
    let texture = std::fs::read(d.join("tex_1.png")).unwrap();
    let scene = std::fs::read(d.join("scene.png")).unwrap();
    // The output is checked before the scene is even read (the scene does not exist).
    for (out, says) in [
        ("dir.png", "is a directory"),
        ("file/x.png", "cannot create directory"),
        ("x.jpg", ".png or .exr"),
    ] {
        let o = run(poxel(d).args(["render", "missing.toml", "-o", out]));
        assert_eq!(o.status.code(), Some(2), "{out}: {}", stderr(&o));
        assert!(
            stderr(&o).contains(out) && stderr(&o).contains(says),
            "{}",
            stderr(&o)
        );
    }
    // Inputs, however they are spelled; the size would take hours if rendering started.
    for (scene_file, out) in [
        ("scene.png", "scene.png"),
        ("scene.toml", "tex_1.png"),
        ("scene.toml", "./sub/../tex_1.png"),
        ("scene.toml", "link.png"),
    ] {
        let o = run(poxel(d).args([
            "render",
            scene_file,
            "--size",
            "16384x16384",
            "--spp",
            "65536",
            "-o",
            out,
        ]));
        assert_eq!(o.status.code(), Some(2), "{out}: {}", stderr(&o));
        assert!(stderr(&o).contains("is the input"), "{}", stderr(&o));
    }
    assert_eq!(std::fs::read(d.join("tex_1.png")).unwrap(), texture);
    assert_eq!(std::fs::read(d.join("scene.png")).unwrap(), scene);
    assert!(temporaries(d).is_empty());
}

#[test]
fn an_output_symlink_is_replaced_and_its_target_left_alone() {
    let dir = scratch();
    let d = dir.path();
    let victim = b"not an image";
    let link = |name: &str| {
        std::fs::write(d.join(format!("victim_{name}")), victim).unwrap();
        std::os::unix::fs::symlink(d.join(format!("victim_{name}")), d.join(name)).unwrap();
    };
    let plain = |name: &str| {
        let meta = std::fs::symlink_metadata(d.join(name)).unwrap();
        assert!(meta.is_file() && !meta.file_type().is_symlink(), "{name}");
        assert_eq!(
            std::fs::read(d.join(format!("victim_{name}"))).unwrap(),
            victim,
            "{name}"
        );
    };
    // render (PNG, EXR), a band, and merge.
    for out in ["out.png", "out.exr", "band.png"] {
        link(out);
        let tile: &[&str] = if out == "band.png" {
            &["--tile", "0/1"]
        } else {
            &[]
        };
        let o = run(poxel(d)
            .args(["render", "scene.toml", "-o", out])
            .args(tile));
        assert!(o.status.success(), "{out}: {}", stderr(&o));
        plain(out);
    }
    link("merged.png");
    let o = run(poxel(d).args(["merge", "-o", "merged.png", "band.png"]));
    assert!(o.status.success(), "{}", stderr(&o));
    plain("merged.png");
    assert_eq!(
        std::fs::read(d.join("merged.png")).unwrap(),
        std::fs::read(d.join("out.png")).unwrap()
    );
    assert!(temporaries(d).is_empty());
}

#[test]
fn the_default_memory_limit_counts_the_address_space_limit() {
    // Under `ulimit -v 3G` a sphere of 16.8 M triangles (about 8 GiB with its BVH) fits the
    // machine's memory but not the address space: refused at once with the estimate, exit 2
    // (it used to panic in the BVH allocation after seconds).
    let dir = common::scratch();
    let d = dir.path();
    std::fs::write(
        d.join("s.toml"),
        "[render]\nsize = [16, 16]\nspp = 1\n\
         [camera]\nposition = [0.0, 0.0, -5.0]\nlook_at = [0.0, 0.0, 0.0]\nfov = 40.0\n\
         [materials.m]\nshader = \"lambert()\"\n\
         [[objects]]\ntype = \"sphere\"\ncenter = [0.0, 0.0, 0.0]\nradius = 1.0\n\
         rings = 2048\nmaterial = \"m\"\n",
    )
    .unwrap();
    let under_ulimit = |kib: u64, args: &[&str]| {
        let mut c = Command::new("sh");
        c.current_dir(d).stdin(Stdio::null());
        c.arg("-c")
            .arg(format!("ulimit -v {kib} && exec \"$0\" \"$@\""))
            .arg(env!("CARGO_BIN_EXE_poxel"))
            .args(args);
        run(&mut c)
    };
    let o = under_ulimit(3 << 20, &["render", "s.toml", "-o", "s.png"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("memory limit"), "{}", stderr(&o));
    assert!(!d.join("s.png").exists());
    // A --memory-limit above what the address space allows: the allocation the budget lets
    // through is refused by the system, reported before it is made (a runtime failure, 1).
    let o = under_ulimit(
        3 << 20,
        &["render", "s.toml", "--memory-limit", "16G", "-o", "s.png"],
    );
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("the system cannot give"),
        "{}",
        stderr(&o)
    );
    assert!(!d.join("s.png").exists());
    // A scene that fits renders as before under the same limit.
    let small = std::fs::read_to_string(d.join("s.toml")).unwrap();
    std::fs::write(
        d.join("small.toml"),
        small.replace("rings = 2048", "rings = 16"),
    )
    .unwrap();
    let o = under_ulimit(3 << 20, &["render", "small.toml", "-o", "small.png"]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn vary_counts_non_finite_samples_takes_specialize_and_refuses_what_scenes_refuse() {
    let dir = scratch();
    let d = dir.path();
    std::fs::write(
        d.join("root.pxl"),
        "shader root(x: float = 1.0) {\n    C += color(sqrt(x));\n}\n",
    )
    .unwrap();
    let scene = std::fs::read_to_string(d.join("scene.toml")).unwrap();
    let scene = scene.replace("checker(scale: 4.0, a: color(0.5)) >> constant()", "root()");
    std::fs::write(
        d.join("root.toml"),
        format!("shaders = [\"root.pxl\"]\n{scene}"),
    )
    .unwrap();
    let vary = |extra: &[&str], out: &str| {
        run(poxel(d)
            .args([
                "render",
                "root.toml",
                "--vary",
                "c.x=-1,4",
                "--stats",
                "-o",
                out,
            ])
            .args(extra))
    };
    // The NaN frame warns and counts, as a plain render does; the other frame is clean.
    let o = vary(&[], "all.exr");
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("warning: material `c` produced"),
        "{}",
        stderr(&o)
    );
    let lines: Vec<serde_json::Value> = (common::text(&o.stdout).lines())
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert!(lines[0]["nonfinite"].as_u64().unwrap() > 0, "{lines:?}");
    assert_eq!(lines[0]["nonfinite"], lines[0]["nonfinite_materials"]["c"]);
    assert_eq!(lines[1]["nonfinite"], 0);
    // --specialize is honoured, and the frames are the same whatever it says (below -O3).
    let o = vary(&["--specialize", "none"], "none.exr");
    assert!(o.status.success(), "{}", stderr(&o));
    for k in 0..2 {
        let read = |stem: &str| std::fs::read(d.join(format!("{stem}_{k}.exr"))).unwrap();
        assert_eq!(read("all"), read("none"), "frame {k}");
    }
    let o = vary(&["--specialize", "none", "-O1"], "o1.exr");
    assert!(o.status.success(), "{}", stderr(&o));
    let o = vary(&["--specialize", "hot"], "hot.exr");
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--specialize hot"), "{}", stderr(&o));
    let o = vary(&["--specialize", "all", "-O1"], "o1all.exr");
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    // Values a scene's `params` would refuse.
    for values in ["c.x=1e30,1", "c.x=1,3e38"] {
        let o = run(poxel(d).args(["render", "root.toml", "--vary", values, "-o", "big.png"]));
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(stderr(&o).contains("out of range"), "{}", stderr(&o));
    }
}

#[test]
fn vary_writes_every_frame_and_checks_every_frame_path_first() {
    let dir = scratch();
    let d = dir.path();
    let o = run(poxel(d).args([
        "render",
        "scene.toml",
        "--vary",
        "c.a=0.1:0.2:0.3,0.9:0.1:0.1,0.2:0.8:0.2",
        "-o",
        "frames/v.png",
    ]));
    assert!(o.status.success(), "{}", stderr(&o));
    let frames: Vec<Vec<u8>> = (0..3)
        .map(|k| std::fs::read(d.join(format!("frames/v_{k}.png"))).unwrap())
        .collect();
    assert!(frames[0] != frames[1] && frames[1] != frames[2]);
    // Frame 1 would be the texture: refused before frame 0 is rendered.
    let texture = std::fs::read(d.join("tex_1.png")).unwrap();
    let o = run(poxel(d).args([
        "render",
        "scene.toml",
        "--vary",
        "c.a=0.1,0.9",
        "-o",
        "tex.png",
    ]));
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("tex_1.png"), "{}", stderr(&o));
    assert!(!d.join("tex_0.png").exists());
    assert_eq!(std::fs::read(d.join("tex_1.png")).unwrap(), texture);
}

#[cfg(unix)]
#[test]
fn output_names_keep_the_bytes_of_names_that_are_not_utf8() {
    use std::ffi::OsStr;
    use std::os::unix::ffi::OsStrExt;
    let dir = scratch();
    let d = dir.path();
    let name = |bytes: &[u8]| d.join(OsStr::from_bytes(bytes));
    // Two scenes whose names differ only in bytes that are not UTF-8, rendered without -o:
    // each output is named after its own scene, neither is the other's.
    for scene in [&b"\xff.toml"[..], b"\xfe.toml"] {
        std::fs::copy(d.join("scene.toml"), name(scene)).unwrap();
        let o = run(poxel(d).arg("render").arg(OsStr::from_bytes(scene)));
        assert!(o.status.success(), "{}", stderr(&o));
    }
    assert!(name(b"\xff.png").is_file() && name(b"\xfe.png").is_file());
    assert!(!name("\u{fffd}.png".as_bytes()).exists());
    // --vary frames of such an output.
    let o = run(poxel(d)
        .args(["render", "scene.toml", "--vary", "c.a=0.1,0.9", "-o"])
        .arg(OsStr::from_bytes(b"\xff.png")));
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(name(b"\xff_0.png").is_file() && name(b"\xff_1.png").is_file());
}

#[test]
fn bands_merge_in_shell_glob_order_into_the_single_render() {
    let dir = scratch();
    let d = dir.path();
    for ext in ["png", "exr"] {
        let whole = format!("whole.{ext}");
        let o = run(poxel(d).args(["render", "scene.toml", "-o", &whole]));
        assert!(o.status.success(), "{}", stderr(&o));
        let n = 12;
        for i in 0..n {
            let o = run(poxel(d).args([
                "render",
                "scene.toml",
                "--tile",
                &format!("{i}/{n}"),
                "-o",
                &format!("bands/band{i}.{ext}"),
            ]));
            assert!(o.status.success(), "{}", stderr(&o));
        }
        // What `band*.png` expands to: band0, band1, band10, band11, band2, …
        let mut bands: Vec<String> = (0..n).map(|i| format!("bands/band{i}.{ext}")).collect();
        bands.sort();
        let merged = format!("frame.{ext}");
        let o = run(poxel(d).args(["merge", "-o", &merged]).args(&bands));
        assert!(o.status.success(), "{}", stderr(&o));
        assert_eq!(
            std::fs::read(d.join(&merged)).unwrap(),
            std::fs::read(d.join(&whole)).unwrap(),
            "{ext}"
        );
        // A duplicate, a missing band, an output that is a band: exit 2, naming the file.
        let dup = &bands[3];
        let o = run(poxel(d)
            .args(["merge", "-o", &format!("bad.{ext}")])
            .args(&bands)
            .arg(dup));
        assert_eq!(o.status.code(), Some(2));
        assert!(
            stderr(&o).contains(&format!("{dup}: cannot merge")),
            "{}",
            stderr(&o)
        );
        let o = run(poxel(d)
            .args(["merge", "-o", &format!("bad.{ext}")])
            .args(&bands[1..]));
        assert_eq!(o.status.code(), Some(2));
        assert!(stderr(&o).contains("0/12 is missing"), "{}", stderr(&o));
        let o = run(poxel(d).args(["merge", "-o", &bands[0]]).args(&bands));
        assert_eq!(o.status.code(), Some(2));
        assert!(stderr(&o).contains("is the input"), "{}", stderr(&o));
        assert!(!d.join(format!("bad.{ext}")).exists());
    }
}

#[test]
fn a_signal_removes_the_temporary_file_and_keeps_the_old_output() {
    let dir = scratch();
    let d = dir.path();
    for (signal, status) in [("TERM", 143), ("INT", 130)] {
        std::fs::write(d.join("out.exr"), "old").unwrap();
        // Long enough to be interrupted: hours of samples (`--force`: past the frame-time
        // limit).
        let mut child = poxel(d)
            .args([
                "render",
                "scene.toml",
                "--size",
                "4096x4096",
                "--spp",
                "4096",
                "--force",
                "-o",
                "out.exr",
            ])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        // The output's temporary file exists while rows are rendered and written (a name
        // seen twice in a row is that file, not the directory probe, which lives for
        // microseconds).
        let mut last = Vec::new();
        let mut polls = 0;
        loop {
            let now = temporaries(d);
            if !now.is_empty() && now == last {
                break;
            }
            last = now;
            polls += 1;
            assert!(polls < 3000, "no temporary file appeared");
            assert!(
                child.try_wait().unwrap().is_none(),
                "the render ended early"
            );
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        let kill = Command::new("kill")
            .args(["-s", signal, &child.id().to_string()])
            .status()
            .unwrap();
        assert!(kill.success());
        let exit = child.wait().unwrap();
        assert_eq!(exit.code(), Some(status), "SIG{signal}");
        assert!(
            temporaries(d).is_empty(),
            "SIG{signal}: {:?}",
            temporaries(d)
        );
        assert_eq!(std::fs::read(d.join("out.exr")).unwrap(), b"old");
    }
}

#[test]
fn a_write_that_fails_exits_1_and_keeps_the_old_output() {
    let dir = scratch();
    let d = dir.path();
    std::fs::write(d.join("out.exr"), "old").unwrap();
    // Files may not grow past a few KiB, and the signal that would kill the process is
    // ignored, so the write fails with EFBIG as a full disk fails with ENOSPC.
    let o = run(Command::new("sh").current_dir(d).arg("-c").arg(format!(
        "trap '' XFSZ; ulimit -f 4; exec '{}' render '{}' --size 64x64 -o out.exr",
        env!("CARGO_BIN_EXE_poxel"),
        examples().join("cornell_box.toml").display()
    )));
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("out.exr") && stderr(&o).contains("writing failed"),
        "{}",
        stderr(&o)
    );
    assert_eq!(std::fs::read(d.join("out.exr")).unwrap(), b"old");
    assert!(temporaries(d).is_empty());
}

#[test]
fn a_radiosity_solve_that_does_not_converge_warns_and_reports_its_residual() {
    let dir = common::scratch();
    let d = dir.path();
    let room = std::fs::read_to_string(examples().join("radiosity_room.toml"))
        .unwrap()
        .replace("tolerance = 0.001", "tolerance = 0.001\nmax_rays = 100")
        .replace(
            "radiosity_indirect()\"\nkd = [0.725",
            "radiosity_indirect() >> ambient(color(0.0))\"\nkd = [0.725",
        )
        .replace(
            "\"cornell_original_mm/",
            &format!("\"{}/", examples().join("cornell_original_mm").display()),
        );
    std::fs::write(d.join("room.toml"), room).unwrap();
    let render = |args: &[&str]| {
        run(poxel(d)
            .args(["render", "room.toml", "--size", "8x8", "--spp", "1"])
            .args(args))
    };
    let o = render(&["--stats", "-o", "room.png"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(
        err.contains("warning: room.toml: radiosity did not converge")
            && err.contains("`render.radiosity.max_rays` (100) was spent"),
        "{err}"
    );
    let stats: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let rad = &stats["radiosity"];
    assert_eq!(rad["stop"], "max_rays", "{stats}");
    assert_eq!(rad["tolerance"].as_f64(), Some(0.001));
    let residual = rad["residual"].as_f64().unwrap();
    assert!(residual > 0.001, "{stats}");
    assert!(
        err.contains(&format!("{residual:.4} of the emitted power")),
        "{err}"
    );
    // Every frame of a `--vary` is made with that solution: the warning comes once.
    let o = render(&["-o", "vary.png", "--vary", "white.intensity=0,0.1"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        stderr(&o).matches("radiosity did not converge").count(),
        1,
        "{}",
        stderr(&o)
    );
}

#[test]
fn light_sampling_is_chosen_on_the_command_line_and_bad_names_exit_2() {
    let dir = common::scratch();
    let d = dir.path();
    let render = |method: &str, out: &str| {
        run(poxel(d)
            .arg("render")
            .arg(examples().join("cornell_box.toml"))
            .args([
                "--size",
                "24x16",
                "--spp",
                "2",
                "--light-sampling",
                method,
                "-o",
                out,
            ]))
    };
    for (method, out) in [("area", "area.png"), ("solid-angle", "solid.png")] {
        let o = render(method, out);
        assert!(o.status.success(), "{method}: {}", stderr(&o));
    }
    // Another estimator of the same image: other noise, so other bytes.
    let (a, s) = (
        std::fs::read(d.join("area.png")).unwrap(),
        std::fs::read(d.join("solid.png")).unwrap(),
    );
    assert_ne!(a, s);
    let o = render("cone", "cone.png");
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(e.contains("`area` or `solid-angle`"), "{e}");
    assert!(!d.join("cone.png").exists());
    // In the scene file: file, line and column.
    std::fs::write(
        d.join("bad.toml"),
        "[render]\nlight_sampling = \"cone\"\n[camera]\nposition = [0.0, 0.0, -3.0]\nlook_at = [0.0, 0.0, 0.0]\n",
    )
    .unwrap();
    let o = run(poxel(d).args(["render", "bad.toml", "-o", "bad.png"]));
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(
        e.contains("bad.toml:2:") && e.contains("`solid-angle`"),
        "{e}"
    );
}

#[test]
fn specialize_chooses_the_strategy_reports_it_and_keeps_the_pixels() {
    let dir = scratch();
    let render = |args: &[&str]| {
        run(poxel(dir.path())
            .args(["render", "scene.toml", "--spp", "2", "--stats"])
            .args(args))
    };
    let mut images = Vec::new();
    for how in ["none", "all", "hot"] {
        let out = format!("{how}.png");
        let o = render(&["--specialize", how, "-o", &out]);
        assert!(o.status.success(), "{how}: {}", stderr(&o));
        let stats: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(stats["specialization"]["strategy"], how, "{stats}");
        images.push(std::fs::read(dir.path().join(out)).unwrap());
    }
    assert!(
        images.iter().all(|i| *i == images[0]),
        "the strategies differ"
    );
    // Specialization is an -O2 pass: asked for at -O0 it is bad input, and so is a typo.
    for args in [
        &["-O0", "--specialize", "all"][..],
        &["--specialize", "some"][..],
    ] {
        let o = render(&[args, &["-o", "bad.png"]].concat());
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains("specialize"), "{}", stderr(&o));
        assert!(!dir.path().join("bad.png").exists());
    }
}

#[test]
fn a_shader_file_shadowing_a_std_shader_warns_in_compile_and_render() {
    let dir = scratch();
    let d = dir.path();
    // `shadowed` without shadow rays; the scene's material uses it.
    std::fs::write(
        d.join("mine.pxl"),
        "// unshadowed, under the std name\nshader shadowed(lit: shader) = each_light(lit);\n\
         material m = shadowed(lambert());\n",
    )
    .unwrap();
    let o = run(poxel(d)
        .env("NO_COLOR", "1")
        .args(["compile", "mine.pxl", "--emit", "stats"]));
    assert!(o.status.success(), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(
        err.starts_with(
            "Warning: shader `shadowed` shadows the standard library's `shadowed` (mine.pxl:2:8)"
        ) && err.contains("<std>/lighting.pxl"),
        "{err}"
    );
    let scene = std::fs::read_to_string(d.join("scene.toml")).unwrap();
    std::fs::write(
        d.join("shadowing.toml"),
        format!("shaders = [\"mine.pxl\"]\n{scene}[materials.s]\nshader = \"m\"\n"),
    )
    .unwrap();
    // Once each, from the render's own session (`--vary` makes no second one to print them).
    for args in [&[][..], &["--vary", "c.a=0.1,0.9"][..]] {
        let o = run(poxel(d)
            .env("NO_COLOR", "1")
            .args(["render", "shadowing.toml", "-o", "s.png"])
            .args(args));
        assert!(o.status.success(), "{args:?}: {}", stderr(&o));
        let err = stderr(&o);
        assert_eq!(
            err.matches(
                "warning: shader `shadowed` shadows the standard library's `shadowed` \
                 (mine.pxl:2:8)"
            )
            .count(),
            1,
            "{args:?}: {err}"
        );
        assert!(err.contains("<std>/lighting.pxl"), "{args:?}: {err}");
    }
}

#[test]
fn without_an_output_render_says_where_it_wrote_the_image() {
    let dir = scratch();
    let d = dir.path();
    let o = run(poxel(d).args(["render", "scene.toml"]));
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(d.join("scene.png").is_file());
    assert_eq!(stderr(&o), "wrote scene.png\n");
    // With -o the name is the user's own: nothing is said.
    let o = run(poxel(d).args(["render", "scene.toml", "-o", "given.png"]));
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(stderr(&o), "");
}

/// The run metadata every record of a run carries (`render --stats`, `--vary --stats`,
/// `bench`'s runs.json): what ran, on what.
fn assert_run_metadata(run: &serde_json::Value, threads: Option<u64>) {
    assert_eq!(run["version"], env!("CARGO_PKG_VERSION"), "{run}");
    for key in ["commit", "cpu", "os", "arch"] {
        assert!(
            run[key].as_str().is_some_and(|s| !s.is_empty()),
            "{key}: {run}"
        );
    }
    assert!(
        ["avx2+fma", "baseline"].contains(&run["isa"].as_str().unwrap_or("")),
        "{run}"
    );
    assert!(run["threads"].as_u64().is_some_and(|n| n >= 1), "{run}");
    if let Some(n) = threads {
        assert_eq!(run["threads"], n, "{run}");
    }
}

#[test]
fn stats_name_the_version_commit_cpu_isa_threads_and_os() {
    let dir = scratch();
    let o = run(poxel(dir.path()).args([
        "render",
        "scene.toml",
        "--threads",
        "2",
        "--stats",
        "-o",
        "a.png",
    ]));
    assert!(o.status.success(), "{}", stderr(&o));
    let stats: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_run_metadata(&stats["run"], Some(2));
    let o = run(poxel(dir.path()).args([
        "render",
        "scene.toml",
        "--vary",
        "c.a=0.1,0.9",
        "--stats",
        "-o",
        "v.png",
    ]));
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8(o.stdout).unwrap();
    for line in text.lines() {
        let frame: serde_json::Value = serde_json::from_str(line).unwrap();
        assert_run_metadata(&frame["run"], None);
    }
    // `--version` names the commit too.
    let o = run(poxel(dir.path()).arg("--version"));
    let version = String::from_utf8(o.stdout).unwrap();
    assert!(
        version.starts_with(&format!("poxel {} (", env!("CARGO_PKG_VERSION"))),
        "{version}"
    );
}

#[test]
fn the_error_budget_reaches_the_o3_render_and_is_refused_elsewhere_or_out_of_range() {
    let dir = common::scratch();
    let d = dir.path();
    std::fs::write(
        d.join("marble.toml"),
        "[render]\nsize = [16, 16]\nspp = 1\n\
         [camera]\nposition = [0.0, 0.0, -3.0]\nlook_at = [0.0, 0.0, 0.0]\nfov = 60.0\n\
         [materials.m]\nshader = \"marble() >> constant()\"\n\
         [[objects]]\ntype = \"quad\"\ncorner = [-2.0, -2.0, 0.0]\nedge_u = [4.0, 0.0, 0.0]\n\
         edge_v = [0.0, 4.0, 0.0]\nmaterial = \"m\"\n",
    )
    .unwrap();
    let render = |args: &[&str]| run(poxel(d).args(["render", "marble.toml"]).args(args));
    let budget_of = |args: &[&str], out: &str| {
        let o = render(&[args, &["--stats", "-o", out]].concat());
        assert!(o.status.success(), "{args:?}: {}", stderr(&o));
        let stats: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        stats["error_budget"].clone()
    };
    assert_eq!(budget_of(&["-O3", "--error-budget", "0"], "exact.exr"), 0.0);
    assert_eq!(budget_of(&["-O3", "--error-budget", "1"], "loose.exr"), 1.0);
    assert_eq!(budget_of(&["-O3", "--error-budget", "1e-3"], "a.exr"), 1e-3);
    assert_eq!(budget_of(&["-O3"], "default.exr"), 1e-5);
    assert_eq!(budget_of(&["-O2"], "o2.exr"), serde_json::Value::Null);
    // The budget reaches the optimizer: budget 0 approximates nothing (the -O2 image, bit for
    // bit), the largest takes fewer fbm octaves and fast math.
    let image = |name: &str| std::fs::read(d.join(name)).unwrap();
    assert_eq!(image("exact.exr"), image("o2.exr"));
    assert_ne!(image("exact.exr"), image("loose.exr"));
    // Below -O3 nothing is approximated: the flag is an error there, not silently unused.
    let o = render(&["-O2", "--error-budget", "1e-3", "-o", "bad.png"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("--error-budget") && stderr(&o).contains("only to -O3"),
        "{}",
        stderr(&o)
    );
    for bad in ["nan", "-1e-3", "1.5", "inf", "abc"] {
        let flag = format!("--error-budget={bad}");
        let o = render(&["-O3", &flag, "-o", "bad.png"]);
        assert_eq!(o.status.code(), Some(2), "{bad}: {}", stderr(&o));
        assert!(stderr(&o).contains("error budget"), "{bad}: {}", stderr(&o));
    }
    assert!(!d.join("bad.png").exists());
}

// ---- progressive rendering (--time-limit) ------------------------------------------------

#[test]
fn a_progressive_render_reports_its_samples_and_has_the_bytes_of_that_many() {
    let dir = scratch();
    let d = dir.path();
    // A limit far above what 6 samples take: the render ends with all of them (1, 1, 2, 2).
    let o = run(poxel(d).args([
        "render",
        "scene.toml",
        "--spp",
        "6",
        "--time-limit",
        "600",
        "--stats",
        "-o",
        "progressive.exr",
    ]));
    assert!(o.status.success(), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(err.contains("pass 1: 1 samples per pixel"), "{err}");
    assert!(
        err.contains("reached 6 samples per pixel in") && err.contains("4 passes; all samples"),
        "{err}"
    );
    let stats: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(stats["progressive"]["samples"], 6, "{stats}");
    assert_eq!(stats["progressive"]["passes"], 4, "{stats}");
    assert_eq!(stats["progressive"]["ended"], "all_samples", "{stats}");
    assert_eq!(stats["progressive"]["time_limit"], 600.0, "{stats}");
    let o = run(poxel(d).args(["render", "scene.toml", "--spp", "6", "-o", "direct.exr"]));
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        std::fs::read(d.join("progressive.exr")).unwrap(),
        std::fs::read(d.join("direct.exr")).unwrap()
    );
}

#[test]
fn progressive_flags_that_cannot_apply_exit_2() {
    let dir = scratch();
    let d = dir.path();
    let cases: &[(&[&str], &str)] = &[
        (&["--time-limit", "0"], "more than 0 seconds"),
        (&["--time-limit", "-3"], "more than 0 seconds"),
        (&["--time-limit", "nan"], "more than 0 seconds"),
        (&["--time-limit", "1e12"], "at most 2592000 s"),
        (&["--time-limit", "inf"], "at most 2592000 s"),
        (&["--time-limit", "ten"], "not a number of seconds"),
        (
            &["--time-limit", "5", "--sampler", "stratified"],
            "sobol (the default) or independent, not stratified",
        ),
        (
            &["--time-limit", "5", "--tile", "0/2"],
            "does not take --tile",
        ),
        (
            &["--time-limit", "5", "--vary", "c.a=0.1,0.2"],
            "does not take --vary",
        ),
        (&["--no-partial"], "applies to a progressive render"),
    ];
    for (args, message) in cases {
        let o = run(poxel(d)
            .args(["render", "scene.toml", "-o", "bad.png"])
            .args(*args));
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(message), "{args:?}: {}", stderr(&o));
        assert!(!d.join("bad.png").exists(), "{args:?}");
    }
}

/// Starts a progressive render of `out` that would take hours (`args` added), waits until
/// its stderr reports the first finished pass, sends `signal`, and returns the exit status and
/// everything it wrote on stderr.
fn interrupt_after_the_first_pass(
    d: &Path,
    signal: &str,
    out: &str,
    args: &[&str],
) -> (std::process::ExitStatus, String) {
    use std::io::BufRead;
    let mut child = poxel(d)
        .args([
            "render",
            "scene.toml",
            "--size",
            "512x512",
            "--spp",
            "65536",
            "--time-limit",
            "36000",
            "-o",
            out,
        ])
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = std::io::BufReader::new(child.stderr.take().unwrap()).lines();
    let mut err = String::new();
    // Blocks on the pipe until a line comes: no sleeps, no timing.
    for line in lines.by_ref() {
        let line = line.unwrap();
        err.push_str(&line);
        err.push('\n');
        if line.starts_with("pass 1:") {
            break;
        }
    }
    assert!(err.contains("pass 1:"), "no pass finished: {err}");
    let kill = Command::new("kill")
        .args(["-s", signal, &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    for line in lines {
        err.push_str(&line.unwrap());
        err.push('\n');
    }
    (child.wait().unwrap(), err)
}

#[test]
fn a_signal_writes_the_passes_finished_of_a_progressive_render() {
    let dir = scratch();
    let d = dir.path();
    for (signal, status) in [("INT", 130), ("TERM", 143)] {
        std::fs::write(d.join("partial.exr"), "old").unwrap();
        let (exit, err) = interrupt_after_the_first_pass(d, signal, "partial.exr", &[]);
        assert_eq!(exit.code(), Some(status), "SIG{signal}: {err}");
        assert!(temporaries(d).is_empty(), "{:?}", temporaries(d));
        // "reached N samples per pixel in … (K passes; stopped by SIGINT)"
        let reached = err
            .lines()
            .find_map(|l| l.strip_prefix("reached "))
            .unwrap_or_else(|| panic!("no samples reported: {err}"));
        assert!(
            reached.contains(&format!("stopped by SIG{signal}")),
            "{err}"
        );
        let n: u32 = reached.split(' ').next().unwrap().parse().unwrap();
        assert!(n >= 1, "{err}");
        // The partial image is that of a render of the samples it reached.
        let o = run(poxel(d)
            .args(["render", "scene.toml", "--size", "512x512"])
            .args(["--spp", &n.to_string(), "-o", "direct.exr"]));
        assert!(o.status.success(), "{}", stderr(&o));
        assert_eq!(
            std::fs::read(d.join("partial.exr")).unwrap(),
            std::fs::read(d.join("direct.exr")).unwrap(),
            "SIG{signal}, {n} samples"
        );
    }
}

#[test]
fn no_partial_writes_nothing_on_a_signal() {
    let dir = scratch();
    let d = dir.path();
    std::fs::write(d.join("partial.exr"), "old").unwrap();
    let (exit, err) = interrupt_after_the_first_pass(d, "INT", "partial.exr", &["--no-partial"]);
    assert_eq!(exit.code(), Some(130), "{err}");
    assert!(!err.contains("reached "), "{err}");
    assert!(temporaries(d).is_empty(), "{:?}", temporaries(d));
    assert_eq!(std::fs::read(d.join("partial.exr")).unwrap(), b"old");
}

// ---- AOVs ------------------------------------------------------------------------------------

#[test]
fn aovs_go_beside_a_png_and_into_an_exr() {
    let dir = scratch();
    let d = dir.path();
    let render = |args: &[&str]| {
        let o = run(poxel(d)
            .args(["render", "scene.toml", "--spp", "2"])
            .args(args));
        assert!(o.status.success(), "{args:?}: {}", stderr(&o));
        o
    };
    // A PNG: one 8-bit preview per AOV beside it; the image itself as without AOVs.
    let o = render(&["--aov", "albedo,depth,material_id", "-o", "a.png"]);
    assert!(
        stderr(&o).contains("wrote the AOVs: a.albedo.png, a.depth.png, a.material_id.png"),
        "{}",
        stderr(&o)
    );
    for name in ["a.albedo.png", "a.depth.png", "a.material_id.png"] {
        let layer = image::open(d.join(name)).unwrap();
        assert_eq!((layer.width(), layer.height()), (32, 24), "{name}");
    }
    assert!(!d.join("a.normal.png").exists());
    render(&["-o", "plain.png"]);
    assert_eq!(
        std::fs::read(d.join("a.png")).unwrap(),
        std::fs::read(d.join("plain.png")).unwrap()
    );
    // The scene's `[render] aovs`, into an EXR's channels.
    let text = std::fs::read_to_string(d.join("scene.toml")).unwrap();
    let text = text.replace("spp = 1\n", "spp = 1\naovs = [\"normal\", \"position\"]\n");
    std::fs::write(d.join("aovs.toml"), text).unwrap();
    let o = run(poxel(d).args(["render", "aovs.toml", "-o", "a.exr"]));
    assert!(o.status.success(), "{}", stderr(&o));
    let exr = std::fs::read(d.join("a.exr")).unwrap();
    let has = |name: &str| {
        let mut n = name.as_bytes().to_vec();
        n.push(0);
        exr.windows(n.len()).any(|w| w == n)
    };
    assert!(has("N.X") && has("N.Z") && has("P.Y") && has("R"));
    assert!(!has("albedo.R") && !has("material_id"));
}

/// AOVs with the other ways of rendering: EXR bands merged into the whole frame's file byte
/// for byte, a progressive render with the AOVs of its samples, `--vary` frames (rendered in
/// full) each with its previews.
#[test]
fn aovs_come_through_bands_progressive_renders_and_varied_frames() {
    let dir = scratch();
    let d = dir.path();
    let render = |args: &[&str]| {
        let o = run(poxel(d)
            .args([
                "render",
                "scene.toml",
                "--spp",
                "2",
                "--aov",
                "albedo,depth",
            ])
            .args(args));
        assert!(o.status.success(), "{args:?}: {}", stderr(&o));
        o
    };
    render(&["-o", "whole.exr"]);
    render(&["--tile", "1/2", "-o", "b1.exr"]);
    render(&["--tile", "0/2", "-o", "b0.exr"]);
    let o = run(poxel(d).args(["merge", "-o", "merged.exr", "b1.exr", "b0.exr"]));
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        std::fs::read(d.join("merged.exr")).unwrap(),
        std::fs::read(d.join("whole.exr")).unwrap()
    );
    // Bands of different AOVs are not one render's.
    let o = run(poxel(d).args([
        "render",
        "scene.toml",
        "--spp",
        "2",
        "--aov",
        "depth",
        "--tile",
        "1/2",
        "-o",
        "c1.exr",
    ]));
    assert!(o.status.success(), "{}", stderr(&o));
    let o = run(poxel(d).args(["merge", "-o", "bad.exr", "b0.exr", "c1.exr"]));
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("holds the AOVs [depth]"),
        "{}",
        stderr(&o)
    );
    assert!(!d.join("bad.exr").exists());
    // A progressive render that reaches all its samples: the bytes of the render above.
    let o = render(&["--time-limit", "600", "-o", "progressive.exr"]);
    assert!(
        stderr(&o).contains("reached 2 samples per pixel"),
        "{}",
        stderr(&o)
    );
    assert_eq!(
        std::fs::read(d.join("progressive.exr")).unwrap(),
        std::fs::read(d.join("whole.exr")).unwrap()
    );
    let o = render(&["--time-limit", "600", "-o", "progressive.png"]);
    assert!(
        stderr(&o).contains("wrote the AOVs: progressive.albedo.png, progressive.depth.png"),
        "{}",
        stderr(&o)
    );
    // --vary: every frame in full, each with its previews.
    let o = render(&["--vary", "c.a=0.1,0.2", "-o", "v.png"]);
    assert!(
        stderr(&o).contains("rendering every frame in full: AOVs are asked for"),
        "{}",
        stderr(&o)
    );
    for name in ["v_0.png", "v_1.png", "v_0.albedo.png", "v_1.depth.png"] {
        assert!(d.join(name).exists(), "{name}: {}", stderr(&o));
    }
}

#[test]
fn unknown_aovs_and_aovs_that_cannot_be_written_exit_2() {
    let dir = scratch();
    let d = dir.path();
    let cases: &[(&[&str], &str)] = &[
        (
            &["--aov", "albedo,normals"],
            "unknown AOV `normals` (did you mean `normal`?)",
        ),
        (
            &["--aov", "depth", "--tile", "0/2"],
            "AOVs of bands (--tile) need an EXR output",
        ),
    ];
    for (args, message) in cases {
        let o = run(poxel(d)
            .args(["render", "scene.toml", "-o", "bad.png"])
            .args(*args));
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(message), "{args:?}: {}", stderr(&o));
        assert!(!d.join("bad.png").exists(), "{args:?}");
    }
}

#[test]
fn a_baked_color4_keeps_its_alpha_in_exr_and_png() {
    let dir = common::scratch();
    std::fs::write(
        dir.path().join("c4.mtlx"),
        r#"<?xml version="1.0"?>
<materialx version="1.39">
  <nodegraph name="NG">
    <premult name="p" type="color4">
      <input name="in" type="color4" value="0.5, 1.0, 0.25, 0.5" />
    </premult>
    <output name="out" type="color4" nodename="p" />
  </nodegraph>
</materialx>
"#,
    )
    .unwrap();
    let bake = |out: &str| {
        run(poxel(dir.path()).args([
            "bake", "c4.mtlx", "--node", "NG/out", "--size", "4x2", "-o", out,
        ]))
    };
    let o = bake("c4.exr");
    assert!(o.status.success(), "{}", stderr(&o));
    let exr = image::open(dir.path().join("c4.exr"))
        .unwrap()
        .into_rgba32f();
    assert!(exr.pixels().all(|p| p.0 == [0.25, 0.5, 0.125, 0.5]));
    let o = bake("c4.png");
    assert!(o.status.success(), "{}", stderr(&o));
    let png = image::open(dir.path().join("c4.png")).unwrap();
    assert_eq!(png.color(), image::ColorType::Rgba8);
    // sRGB colour, linear alpha (0.5 → 128).
    let srgb = |c: f32| poxel_renderer::film::srgb8(c);
    let want = [srgb(0.25), srgb(0.5), srgb(0.125), 128];
    assert!(png.into_rgba8().pixels().all(|p| p.0 == want));
}
