//! Output files: paths checked before work (directories made, no input overwritten), the list
//! of files a render reads, streamed rows, byte-reproducible PNG and EXR, band metadata and
//! the checks of merge, and temporary files that never outlive a failed write.

mod common;

use common::{mkfifo, prepare, scratch};
use poxel_optimizer::Level;
use poxel_renderer::film::{self, Band, Film, Format, ImageLayout, OutputTarget};
use poxel_renderer::prepare::{CompileOptions, Compiled};
use poxel_renderer::{scene, RenderOptions, Renderer, SceneError};
use std::path::{Path, PathBuf};

/// A scene reading every kind of input: a shader file importing another, a texture named by
/// shader source, an OBJ with its MTL and the MTL's texture.
fn scene_dir() -> tempfile::TempDir {
    let dir = scratch();
    let d = dir.path();
    let write = |name: &str, text: &str| std::fs::write(d.join(name), text).unwrap();
    let texture = |name: &str, rgb: [u8; 3]| {
        image::RgbImage::from_pixel(2, 2, image::Rgb(rgb))
            .save(d.join(name))
            .unwrap()
    };
    texture("tex.png", [200, 100, 50]);
    texture("kd.png", [20, 200, 90]);
    write(
        "more.pxl",
        "shader flat_texture() = texture_map(\"tex.png\") >> constant();\n",
    );
    write(
        "m.pxl",
        "import \"more.pxl\";\nmaterial textured = flat_texture();\n",
    );
    write(
        "quad.obj",
        "mtllib quad.mtl\nv -2 -2 1\nv 0 -2 1\nv 0 2 1\nv -2 2 1\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n\
         usemtl m\nf 1/1 2/2 3/3\nf 1/1 3/3 4/4\n",
    );
    write("quad.mtl", "newmtl m\nKd 1 1 1\nillum 0\nmap_Kd kd.png\n");
    write(
        "scene.toml",
        "shaders = [\"m.pxl\"]\n[render]\nsize = [24, 20]\nspp = 2\n\
         [camera]\nposition = [0.0, 0.0, -3.0]\nlook_at = [0.0, 0.0, 0.0]\nfov = 60.0\n\
         [[lights]]\ntype = \"point\"\nposition = [0.0, 0.0, -3.0]\nintensity = [5.0, 5.0, 5.0]\n\
         [materials.t]\nshader = \"textured\"\n\
         [[objects]]\ntype = \"quad\"\ncorner = [0.0, -2.0, 0.0]\nedge_u = [2.0, 0.0, 0.0]\n\
         edge_v = [0.0, 4.0, 0.0]\nmaterial = \"t\"\n\
         [[objects]]\ntype = \"obj\"\nfile = \"quad.obj\"\n",
    );
    dir
}

fn prepared(dir: &Path) -> Renderer {
    let s = scene::load(&dir.join("scene.toml")).unwrap_or_else(|e| panic!("{e}"));
    prepare(s, Level::O2)
}

fn canonical(p: &Path) -> PathBuf {
    std::fs::canonicalize(p).unwrap()
}

#[test]
fn the_input_list_holds_every_file_the_render_reads() {
    let dir = scene_dir();
    let d = dir.path();
    let s = scene::load(&d.join("scene.toml")).unwrap();
    let compiled = Compiled::new(s, CompileOptions::level(Level::O2)).unwrap();
    let inputs: Vec<PathBuf> = compiled.scene.inputs.iter().map(|p| canonical(p)).collect();
    for name in [
        "scene.toml",
        "quad.obj",
        "quad.mtl",
        "kd.png",
        "m.pxl",
        "more.pxl",
        "tex.png",
    ] {
        assert!(
            inputs.contains(&canonical(&d.join(name))),
            "{name} missing from {inputs:?}"
        );
    }
    // The list is what the prepared renderer keeps too.
    let expected = compiled.scene.inputs.clone();
    let r = compiled.assemble().unwrap().renderer;
    assert_eq!(r.scene.inputs, expected);
}

#[test]
fn an_output_is_checked_before_any_work() {
    let dir = scratch();
    let d = dir.path();
    // Missing directories are made.
    let t = OutputTarget::prepare(&d.join("a/b/x.png")).unwrap();
    assert_eq!(t.format, Format::Png);
    assert!(d.join("a/b").is_dir());
    // Bad names and bad places, each naming the path.
    std::fs::create_dir(d.join("dir.png")).unwrap();
    std::fs::write(d.join("file"), "x").unwrap();
    std::fs::write(d.join("ro.png"), "x").unwrap();
    let mut perm = std::fs::metadata(d.join("ro.png")).unwrap().permissions();
    perm.set_readonly(true);
    std::fs::set_permissions(d.join("ro.png"), perm).unwrap();
    let fifo = d.join("fifo.png");
    mkfifo(&fifo);
    std::os::unix::fs::symlink(d.join("nowhere/x.png"), d.join("dangling.png")).unwrap();
    for (path, says) in [
        (d.join("x.jpg"), ".png or .exr"),
        (d.join("dir.png"), "is a directory"),
        (d.join("file/x.png"), "cannot create directory"),
        (d.join("ro.png"), "read-only"),
        (fifo.clone(), "not a regular file"),
    ] {
        let e = OutputTarget::prepare(&path).unwrap_err();
        assert!(matches!(e, SceneError::Output { .. }), "{e:?}");
        let text = e.to_string();
        assert!(text.contains(&*path.to_string_lossy()), "{text}");
        assert!(text.contains(says), "{text}");
    }
    // A dangling symbolic link is replaced like any other link (its target is never made).
    let film = Film::new(2, 2, 0, 2);
    film.write(&d.join("dangling.png")).unwrap();
    assert!(std::fs::symlink_metadata(d.join("dangling.png"))
        .unwrap()
        .is_file());
    assert!(!d.join("nowhere").exists());
    // No probe file is left behind.
    assert_eq!(temporaries(d), Vec::<String>::new());
    assert_eq!(temporaries(&d.join("a/b")), Vec::<String>::new());
}

#[test]
fn an_output_that_is_an_input_is_refused_whatever_the_path() {
    let dir = scratch();
    let d = dir.path();
    std::fs::create_dir(d.join("sub")).unwrap();
    std::fs::write(d.join("in.png"), "input").unwrap();
    std::fs::hard_link(d.join("in.png"), d.join("hard.png")).unwrap();
    std::os::unix::fs::symlink(d.join("in.png"), d.join("soft.png")).unwrap();
    let inputs = [d.join("in.png")];
    for alias in [
        "in.png",
        "sub/../in.png",
        "./in.png",
        "hard.png",
        "soft.png",
    ] {
        let t = OutputTarget::prepare(&d.join(alias)).unwrap();
        let e = t
            .refuse_inputs(inputs.iter().map(PathBuf::as_path))
            .unwrap_err();
        assert!(
            matches!(&e, SceneError::OutputIsInput { input, .. } if input == &inputs[0]),
            "{alias}: {e:?}"
        );
    }
    let t = OutputTarget::prepare(&d.join("other.png")).unwrap();
    t.refuse_inputs(inputs.iter().map(PathBuf::as_path))
        .unwrap();
    // A symbolic link is replaced, not written through: the file it pointed to is left as it
    // was (PNG and EXR alike), and the link's path holds the image.
    let film = Film::new(2, 2, 0, 2);
    for (link, format) in [("link.png", Format::Png), ("link.exr", Format::Exr)] {
        std::fs::write(d.join("victim.txt"), "old").unwrap();
        std::os::unix::fs::symlink(d.join("victim.txt"), d.join(link)).unwrap();
        film.write(&d.join(link)).unwrap();
        let meta = std::fs::symlink_metadata(d.join(link)).unwrap();
        assert!(meta.is_file() && !meta.file_type().is_symlink(), "{link}");
        assert_eq!(
            std::fs::read(d.join(link)).unwrap(),
            film.encode(format).unwrap()
        );
        assert_eq!(
            std::fs::read(d.join("victim.txt")).unwrap(),
            b"old",
            "{link}"
        );
    }
    assert_eq!(std::fs::read(d.join("in.png")).unwrap(), b"input");
}

/// Hidden temporary files in `dir`.
fn temporaries(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.') && n.ends_with(".tmp"))
        .collect();
    names.sort();
    names
}

#[test]
fn a_failed_write_leaves_the_old_file_and_no_temporary() {
    let dir = scratch();
    let d = dir.path();
    let out = d.join("x.exr");
    std::fs::write(&out, "old").unwrap();
    let target = OutputTarget::prepare(&out).unwrap();
    let layout = ImageLayout {
        width: 4,
        rows: 3,
        band: None,
        aovs: Default::default(),
        alpha: false,
    };
    // The producer fails half way (as a render would).
    let e = film::write_image(&target, layout, |rows| {
        rows.linear_row(&[[0.5; 3]; 4])?;
        Err(SceneError::invalid("scene.toml", "render", "stopped"))
    })
    .unwrap_err();
    assert!(e.to_string().contains("stopped"), "{e}");
    // Too few rows, a row of the wrong width, 8-bit rows into an EXR: refused, not written.
    for fill in [
        (|rows: &mut dyn film::RowWriter| rows.linear_row(&[[0.5; 3]; 4]))
            as fn(&mut dyn film::RowWriter) -> Result<(), SceneError>,
        |rows| rows.linear_row(&[[0.5; 3]; 5]),
        |rows| rows.srgb8_row(&[0; 12]),
    ] {
        let e = film::write_image(&target, layout, fill).unwrap_err();
        assert!(matches!(e, SceneError::Output { .. }), "{e:?}");
    }
    assert_eq!(std::fs::read(&out).unwrap(), b"old");
    assert_eq!(temporaries(d), Vec::<String>::new());
    // Names the old writer would have used, planted as links to a victim: never followed.
    std::fs::write(d.join("victim"), "victim").unwrap();
    for pid in [std::process::id(), 0, 1] {
        let _ = std::os::unix::fs::symlink(d.join("victim"), d.join(format!(".x.exr.{pid}.tmp")));
    }
    Film::new(4, 3, 0, 3).write(&out).unwrap();
    assert_eq!(std::fs::read(d.join("victim")).unwrap(), b"victim");
    assert!(
        SceneError::Write {
            path: out.clone(),
            source: std::io::Error::from(std::io::ErrorKind::StorageFull)
        }
        .is_runtime_failure()
            && !e.is_runtime_failure()
    );
}

#[test]
fn rows_stream_in_order_and_a_failing_sink_stops_the_render() {
    let dir = scene_dir();
    let r = prepared(dir.path());
    let opts = RenderOptions {
        size: Some((37, 41)),
        ..RenderOptions::default()
    };
    let (film, _) = r.render(&opts).unwrap();
    let mut rows = Vec::new();
    r.render_rows(&opts, |row, _| {
        rows.extend_from_slice(row);
        Ok(())
    })
    .unwrap();
    let bits = |p: &[[f32; 3]]| -> Vec<u32> { p.iter().flatten().map(|x| x.to_bits()).collect() };
    assert_eq!(bits(&rows), bits(&film.pixels));
    assert!(
        film.pixels.iter().any(|p| *p != film.pixels[0]),
        "a uniform image"
    );
    let mut seen = 0;
    let e = r
        .render_rows(&opts, |_, _| {
            seen += 1;
            if seen == 3 {
                Err(SceneError::invalid("x", "sink", "full"))
            } else {
                Ok(())
            }
        })
        .unwrap_err();
    assert!(e.to_string().contains("full"));
    assert_eq!(seen, 3);
}

/// The pixels of a PNG or EXR file as the `image` crate decodes them.
fn decoded(path: &Path) -> image::DynamicImage {
    image::ImageReader::open(path).unwrap().decode().unwrap()
}

#[test]
fn files_hold_the_pixels_and_are_byte_reproducible() {
    let dir = scene_dir();
    let d = dir.path();
    let r = prepared(d);
    let opts = RenderOptions {
        size: Some((40, 35)),
        ..RenderOptions::default()
    };
    let (film, _) = r.render(&opts).unwrap();
    let (again, _) = r.render(&opts).unwrap();
    for format in [Format::Png, Format::Exr] {
        assert_eq!(film.encode(format).unwrap(), again.encode(format).unwrap());
    }
    film.write(&d.join("f.png")).unwrap();
    film.write(&d.join("f.exr")).unwrap();
    assert_eq!(
        decoded(&d.join("f.png")).to_rgb8().into_raw(),
        film.to_srgb8()
    );
    let exr: Vec<u32> = decoded(&d.join("f.exr"))
        .to_rgb32f()
        .into_raw()
        .iter()
        .map(|x| x.to_bits())
        .collect();
    let want: Vec<u32> = film.pixels.iter().flatten().map(|x| x.to_bits()).collect();
    assert_eq!(exr, want);
}

/// Writes bands `0..n` of the frame to `DIR/band{i}.EXT`.
fn write_bands(r: &Renderer, opts: &RenderOptions, n: u32, dir: &Path, ext: &str) -> Vec<PathBuf> {
    (0..n)
        .map(|i| {
            let (band, _) = r
                .render(&RenderOptions {
                    tile: Some((i, n)),
                    size: opts.size,
                    ..RenderOptions::default()
                })
                .unwrap();
            let p = dir.join(format!("band{i}.{ext}"));
            band.write(&p).unwrap();
            p
        })
        .collect()
}

#[test]
fn merging_bands_in_any_order_gives_the_single_render_and_bad_sets_are_refused() {
    let dir = scene_dir();
    let d = dir.path();
    let r = prepared(d);
    let opts = RenderOptions {
        size: Some((21, 37)),
        ..RenderOptions::default()
    };
    let (whole, _) = r.render(&opts).unwrap();
    for ext in ["png", "exr"] {
        let format = Format::of(Path::new(ext).with_extension(ext).as_path()).unwrap();
        let bands = write_bands(&r, &opts, 5, d, ext);
        let mut shuffled = bands.clone();
        shuffled.reverse();
        shuffled.swap(1, 3);
        let merged = d.join(format!("merged.{ext}"));
        film::merge(&shuffled, &merged).unwrap();
        assert_eq!(
            std::fs::read(&merged).unwrap(),
            whole.encode(format).unwrap(),
            "{ext}"
        );
        // The merged file is a whole frame: it is no band.
        let e = film::merge(
            std::slice::from_ref(&merged),
            &d.join(format!("again.{ext}")),
        )
        .unwrap_err();
        assert!(e.to_string().contains("no band metadata"), "{e}");

        let names_file = |e: &SceneError, file: &Path| matches!(e, SceneError::Band { path, .. } if path == file);
        let fails =
            |list: &[PathBuf]| film::merge(list, &d.join(format!("bad.{ext}"))).unwrap_err();
        // A duplicate, a gap, a missing last band.
        let e = fails(&[&bands[..], &bands[2..3]].concat());
        assert!(names_file(&e, &bands[2]), "{e:?}");
        let e = fails(&[&bands[..2], &bands[3..]].concat());
        assert!(
            names_file(&e, &bands[3]) && e.to_string().contains("2/5 is missing"),
            "{e}"
        );
        let e = fails(&bands[..4]);
        assert!(
            names_file(&e, &bands[3]) && e.to_string().contains("missing"),
            "{e}"
        );
        // A band of another split, and one of another frame size.
        let other = scratch();
        let thirds = write_bands(&r, &opts, 3, other.path(), ext);
        let e = fails(&[&bands[..4], &thirds[2..]].concat());
        assert!(names_file(&e, &thirds[2]), "{e:?}");
        let wider = write_bands(
            &r,
            &RenderOptions {
                size: Some((22, 37)),
                ..RenderOptions::default()
            },
            5,
            other.path(),
            ext,
        );
        let e = fails(&[&bands[..4], &wider[4..]].concat());
        assert!(names_file(&e, &wider[4]), "{e:?}");
        // A file without band metadata, and one of the other format.
        let plain = d.join(format!("plain.{ext}"));
        whole.write(&plain).unwrap();
        let e = fails(&[&bands[..4], std::slice::from_ref(&plain)].concat());
        assert!(names_file(&e, &plain), "{e:?}");
        let other_ext = if ext == "png" { "exr" } else { "png" };
        let foreign = write_bands(&r, &opts, 5, other.path(), other_ext);
        let e = fails(&[&bands[..4], &foreign[4..]].concat());
        assert!(names_file(&e, &foreign[4]), "{e:?}");
        // An output that is one of the bands.
        let e = film::merge(&bands, &bands[0]).unwrap_err();
        assert!(matches!(e, SceneError::OutputIsInput { .. }), "{e:?}");
        // Nothing was written by a refused merge.
        assert!(!d.join(format!("bad.{ext}")).exists());
        assert_eq!(temporaries(d), Vec::<String>::new());
    }
}

#[test]
fn a_band_file_names_its_band_and_a_corrupt_band_is_refused() {
    let dir = scene_dir();
    let d = dir.path();
    let r = prepared(d);
    let opts = RenderOptions {
        size: Some((16, 10)),
        ..RenderOptions::default()
    };
    let bands = write_bands(&r, &opts, 3, d, "png");
    let bytes = std::fs::read(&bands[1]).unwrap();
    let text = Band::new(1, 3, 16, 10).unwrap().to_text();
    assert!(bytes.windows(text.len()).any(|w| w == text.as_bytes()));
    // Cut the image data short: an error naming the file, no output.
    std::fs::write(&bands[1], &bytes[..bytes.len() - 30]).unwrap();
    let out = d.join("m.png");
    let e = film::merge(&bands, &out).unwrap_err();
    assert!(
        matches!(&e, SceneError::Band { path, .. } if path == &bands[1]),
        "{e:?}"
    );
    assert!(!out.exists());
    assert_eq!(temporaries(d), Vec::<String>::new());
}
