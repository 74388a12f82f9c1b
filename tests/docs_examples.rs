//! Every code example of the documentation (`README.md`, `compiler/README.md`,
//! `renderer/README.md`, `docs/*.md`) is checked, so the docs cannot drift from the code. The
//! info string of a fence says what a block is, and every fence has one:
//!
//! - ` ```pxl ` — a whole `.pxl` file: added to a session as a user's file (std shadowing
//!   allowed, with its warning), every material lowered, generated and verified;
//! - ` ```pxl file=NAME.pxl ` — the same, and written as `NAME.pxl` beside the whole scenes
//!   of the same document, so a scene's `shaders = ["NAME.pxl"]` finds it;
//! - ` ```toml ` — a whole scene file: loaded (every key and value checked) and its
//!   materials' shader expressions compiled in the scene's session;
//! - ` ```toml fragment ` — a part of a scene file (some sections): valid TOML;
//! - anything else (` ```sh `, ` ```rust `, ` ```text ` for diagrams and pseudo-code) is not
//!   checked here. A fence without an info string is an error: say what it is.

use poxel_renderer::prepare::SceneSession;
use std::path::{Path, PathBuf};

/// One fenced code block.
struct Block {
    /// The document and the line of the opening fence, for messages.
    place: String,
    /// The info string's words (the language first).
    info: Vec<String>,
    text: String,
}

/// The documents checked, relative to the workspace.
fn documents() -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut docs = vec![
        root.join("README.md"),
        root.join("compiler/README.md"),
        root.join("renderer/README.md"),
    ];
    let mut more: Vec<PathBuf> = std::fs::read_dir(root.join("docs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "md"))
        .collect();
    more.sort();
    docs.extend(more);
    docs
}

/// The fenced blocks of `text` (fences of backticks or tildes, indented or not).
fn blocks(name: &str, text: &str) -> Vec<Block> {
    let mut out = Vec::new();
    let mut lines = text.lines().enumerate();
    while let Some((i, line)) = lines.next() {
        let t = line.trim_start();
        let Some(ch) = t.chars().next().filter(|c| *c == '`' || *c == '~') else {
            continue;
        };
        let fence: String = t.chars().take_while(|c| *c == ch).collect();
        if fence.len() < 3 {
            continue;
        }
        let info: Vec<String> = t[fence.len()..]
            .split_whitespace()
            .map(str::to_string)
            .collect();
        let mut body = String::new();
        let mut closed = false;
        for (_, l) in lines.by_ref() {
            let lt = l.trim_start();
            if lt.starts_with(&fence) && lt[fence.len()..].trim().is_empty() {
                closed = true;
                break;
            }
            body.push_str(l);
            body.push('\n');
        }
        assert!(closed, "{name}:{}: the code block is not closed", i + 1);
        out.push(Block {
            place: format!("{name}:{}", i + 1),
            info,
            text: body,
        });
    }
    out
}

/// The value of `key=VALUE` in a block's info string.
fn attribute<'b>(b: &'b Block, key: &str) -> Option<&'b str> {
    b.info[1..]
        .iter()
        .find_map(|w| w.strip_prefix(key)?.strip_prefix('='))
}

/// Compiles a `pxl` block as a user's file: every material to verified bytecode.
fn check_pxl(b: &Block) -> Result<(), String> {
    let mut s = poxel_compiler::Session::new();
    s.add_source(&format!("{}.pxl", b.place), &b.text)
        .map_err(|d| d.render(false))?;
    for m in s.materials() {
        let f = s.lower(&m, &[]).map_err(|d| d.render(false))?;
        poxel_vm::verify(poxel_compiler::codegen(&f))
            .map_err(|e| format!("material `{m}` does not verify: {e}"))?;
    }
    Ok(())
}

/// Loads a whole-scene `toml` block in `dir` (which holds the document's named `.pxl`
/// blocks) and compiles its materials' shader expressions.
fn check_scene(b: &Block, dir: &Path) -> Result<(), String> {
    let path = dir.join("scene.toml");
    std::fs::write(&path, &b.text).unwrap();
    let scene = poxel_renderer::scene::load(&path).map_err(|e| e.to_string())?;
    SceneSession::new(&scene).map_err(|e| e.to_string())?;
    Ok(())
}

fn check(b: &Block, dir: &Path) -> Result<(), String> {
    let Some(lang) = b.info.first() else {
        return Err(
            "a fence without an info string: write ```pxl, ```toml, ```toml fragment, \
             ```sh, ```rust or ```text"
                .into(),
        );
    };
    match (lang.as_str(), b.info.get(1).map(String::as_str)) {
        ("pxl", None) => check_pxl(b),
        ("pxl", Some(_)) if attribute(b, "file").is_some() && b.info.len() == 2 => check_pxl(b),
        ("toml", None) => check_scene(b, dir),
        ("toml", Some("fragment")) if b.info.len() == 2 => toml::from_str::<toml::Table>(&b.text)
            .map(|_| ())
            .map_err(|e| e.to_string()),
        ("pxl" | "toml", _) => Err(format!(
            "unknown info string `{}`: pxl blocks take `file=NAME.pxl`, toml blocks `fragment`",
            b.info.join(" ")
        )),
        _ => Ok(()),
    }
}

#[test]
fn every_pxl_and_toml_example_of_the_docs_compiles() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut failures = Vec::new();
    let mut checked = 0;
    for doc in documents() {
        let name = doc.strip_prefix(root).unwrap().display().to_string();
        let text = std::fs::read_to_string(&doc).unwrap();
        let blocks = blocks(&name, &text);
        let dir = tempfile::tempdir().unwrap();
        for b in &blocks {
            if let Some(file) = attribute(b, "file").filter(|_| b.info[0] == "pxl") {
                std::fs::write(dir.path().join(file), &b.text).unwrap();
            }
        }
        for b in &blocks {
            if matches!(b.info.first().map(String::as_str), Some("pxl" | "toml")) {
                checked += 1;
            }
            if let Err(e) = check(b, dir.path()) {
                failures.push(format!("{}: {e}", b.place));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
    // README's example, the scene examples, OpenPBR's materials at least.
    assert!(checked >= 7, "only {checked} pxl/toml blocks found");
}

#[test]
fn blocks_are_found_with_their_info_strings() {
    let text = "intro\n```pxl file=a.pxl\nmaterial m = lambert();\n```\n\n  ~~~~toml fragment\n  x = 1\n  y = \"```\"\n  ~~~~\n```\nplain\n```\n";
    let b = blocks("t.md", text);
    assert_eq!(b.len(), 3);
    assert_eq!((b[0].place.as_str(), b[0].info.len()), ("t.md:2", 2));
    assert_eq!(attribute(&b[0], "file"), Some("a.pxl"));
    assert_eq!(b[1].info, vec!["toml".to_string(), "fragment".to_string()]);
    assert_eq!(b[1].text, "  x = 1\n  y = \"```\"\n");
    let dir = tempfile::tempdir().unwrap();
    assert!(check(&b[0], dir.path()).is_ok());
    assert!(check(&b[1], dir.path()).is_ok());
    assert!(check(&b[2], dir.path())
        .unwrap_err()
        .contains("without an info string"));
    // A block that does not compile, and an unknown mark, fail.
    let bad = blocks(
        "t.md",
        "```pxl\nmaterial m = nope();\n```\n```toml example\nx = 1\n```\n",
    );
    assert!(check(&bad[0], dir.path()).unwrap_err().contains("`nope`"));
    assert!(check(&bad[1], dir.path())
        .unwrap_err()
        .contains("unknown info string"));
}
