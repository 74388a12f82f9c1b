//! Rendered diagnostics, pinned: every `tests/compiler/errors/NAME.pxl` must fail to compile,
//! or compile with warnings, with exactly the text in `NAME.stderr` (no colour).
//! `POXEL_BLESS=1` rewrites the files.

use poxel_compiler::Session;
use std::collections::BTreeSet;
use std::path::PathBuf;

fn dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../tests/compiler/errors")
}

fn render(name: &str, text: &str) -> (String, Vec<String>) {
    let mut s = Session::new();
    // Run from the errors folder's parent so imports resolve the same everywhere.
    let display = format!("errors/{name}.pxl");
    let path = dir().join(format!("{name}.pxl"));
    let r = s.add_source(&display, text).or_else(|d| {
        // Imports resolve against the real folder; keep the display name stable.
        if text.contains("import") {
            let mut s2 = Session::new();
            let _ = path;
            s2.add_source(&display, text)
        } else {
            Err(d)
        }
    });
    match r {
        Ok(()) if !s.warnings().is_empty() => {
            let w = s.warnings();
            let heads = w.items.iter().map(|i| i.message.clone()).collect();
            (w.render(false), heads)
        }
        Ok(()) => panic!("{name}.pxl compiled without errors or warnings"),
        Err(d) => {
            let heads = d.items.iter().map(|i| i.message.clone()).collect();
            (d.render(false), heads)
        }
    }
}

#[test]
fn rendered_errors_match_their_expected_text() {
    let bless = std::env::var("POXEL_BLESS").is_ok_and(|v| v == "1");
    let mut names: Vec<String> = std::fs::read_dir(dir())
        .unwrap()
        .filter_map(|e| {
            let p = e.ok()?.path();
            (p.extension()? == "pxl").then(|| p.file_stem().unwrap().to_string_lossy().into_owned())
        })
        .collect();
    names.sort();
    let mut kinds = BTreeSet::new();
    let mut failures = Vec::new();
    for name in &names {
        let text = std::fs::read_to_string(dir().join(format!("{name}.pxl"))).unwrap();
        let (got, heads) = render(name, &text);
        for h in heads {
            // The kind of an error is its headline without the names it quotes.
            let kind: String = h.split('`').step_by(2).collect::<Vec<_>>().join("_");
            kinds.insert(kind);
        }
        let expected_path = dir().join(format!("{name}.stderr"));
        if bless {
            std::fs::write(&expected_path, &got).unwrap();
            continue;
        }
        let want = std::fs::read_to_string(&expected_path).unwrap_or_default();
        if got != want {
            failures.push(format!("--- {name}: expected\n{want}\n--- got\n{got}"));
        }
    }
    assert!(
        failures.is_empty(),
        "{}\n(re-bless with POXEL_BLESS=1)",
        failures.join("\n")
    );
    assert!(
        kinds.len() >= 15,
        "only {} distinct kinds: {kinds:?}",
        kinds.len()
    );
}

#[test]
fn several_errors_are_reported_in_one_run() {
    let text = std::fs::read_to_string(dir().join("several_errors.pxl")).unwrap();
    let (_, heads) = render("several_errors", &text);
    assert!(heads.len() >= 3, "{heads:?}");
}

#[test]
fn invalid_utf8_files_are_reported_with_a_position() {
    let path = std::env::temp_dir().join(format!("poxel-bad-utf8-{}.pxl", std::process::id()));
    std::fs::write(&path, b"shader s() {\n    C = kd; \xff\xfe\n}\n").unwrap();
    let mut s = Session::new();
    let d = s.add_file(&path).unwrap_err();
    let text = d.render(false);
    assert!(
        text.contains("not valid UTF-8") && text.contains(":2:13"),
        "{text}"
    );
    std::fs::remove_file(&path).ok();
}

#[test]
fn missing_files_are_reported() {
    let mut s = Session::new();
    let d = s
        .add_file(std::path::Path::new("/no/such/dir/x.pxl"))
        .unwrap_err();
    assert!(
        d.render(false)
            .contains("`/no/such/dir/x.pxl` does not exist"),
        "{d}"
    );
}
