//! The renderer's layering: no import circle between the files of `renderer/src`, and `lib.rs`
//! only lists modules and re-exports (`lib.rs`'s documentation draws the layers).
//!
//! An import is a `use` of a `crate::…`, `super::…` or child-module path, or such a path
//! written out in code; it points to the file that defines the module it names (the longest
//! prefix of the path that is a file). A file may use its own folder's `mod.rs`, the room's
//! shared helpers; `lib.rs` is no such room: an item defined or re-exported there and used
//! below it would tie the crate into one circle. Test code (after the first `#[cfg(test)]`,
//! and `tests.rs` files) is left out, as it may reach anything it tests.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The source files below `dir`, by their path relative to `src`.
fn sources(src: &Path, dir: &Path, out: &mut BTreeMap<String, String>) {
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .expect("renderer/src is readable")
        .map(|e| e.expect("a directory entry").path())
        .collect();
    entries.sort();
    for path in entries {
        if path.is_dir() {
            sources(src, &path, out);
        } else if path.extension().is_some_and(|e| e == "rs")
            && path.file_name().is_some_and(|n| n != "tests.rs")
        {
            let rel = path.strip_prefix(src).expect("below src");
            let rel = rel.to_string_lossy().replace('\\', "/");
            let text = std::fs::read_to_string(&path).expect("a readable source file");
            out.insert(rel, text);
        }
    }
}

/// The module path of a file: `frame/tiles.rs` is `[frame, tiles]`, `frame/mod.rs` and
/// `frame.rs` are `[frame]`, `lib.rs` is `[]`.
fn module_of(file: &str) -> Vec<String> {
    let mut parts: Vec<String> = file
        .trim_end_matches(".rs")
        .split('/')
        .map(String::from)
        .collect();
    if matches!(parts.last().map(String::as_str), Some("mod" | "lib")) {
        parts.pop();
    }
    parts
}

/// The file defining the longest prefix of module path `parts`.
fn file_of(files: &BTreeMap<String, String>, parts: &[String]) -> Option<String> {
    for k in (0..=parts.len()).rev() {
        let candidates = if k == 0 {
            vec!["lib.rs".to_string()]
        } else {
            let base = parts[..k].join("/");
            vec![format!("{base}.rs"), format!("{base}/mod.rs")]
        };
        if let Some(c) = candidates.into_iter().find(|c| files.contains_key(c)) {
            return Some(c);
        }
    }
    None
}

/// `text` without comments and without its test code.
fn code(text: &str) -> String {
    let text = text.split("#[cfg(test)]").next().unwrap_or_default();
    text.lines()
        .map(|l| match l.find("//") {
            Some(i) => &l[..i],
            None => l,
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// `a::{b, c::{d, e}}` → `a::b`, `a::c::d`, `a::c::e` (each as its segments).
fn expand(prefix: &[String], tree: &str) -> Vec<Vec<String>> {
    let tree = tree.trim();
    let Some(open) = tree.find('{') else {
        let path = tree.split(" as ").next().unwrap_or_default();
        let mut p = prefix.to_vec();
        p.extend(
            path.split("::")
                .map(str::trim)
                .filter(|s| !s.is_empty())
                .map(String::from),
        );
        return vec![p];
    };
    let mut head = prefix.to_vec();
    head.extend(
        tree[..open]
            .split("::")
            .map(str::trim)
            .filter(|s| !s.is_empty())
            .map(String::from),
    );
    let inner = &tree[open + 1..tree.rfind('}').unwrap_or(tree.len())];
    let (mut items, mut depth, mut current) = (Vec::new(), 0, String::new());
    for c in inner.chars() {
        match c {
            '{' => depth += 1,
            '}' => depth -= 1,
            ',' if depth == 0 => {
                items.push(std::mem::take(&mut current));
                continue;
            }
            _ => {}
        }
        current.push(c);
    }
    items.push(current);
    items
        .iter()
        .filter(|i| !i.trim().is_empty())
        .flat_map(|i| expand(&head, i))
        .collect()
}

/// Every module path `file` (module `me`) refers to, resolved from `crate`, `super` or itself.
fn referenced_paths(files: &BTreeMap<String, String>, file: &str, text: &str) -> Vec<Vec<String>> {
    let me = module_of(file);
    let is_dir_module = file.ends_with("mod.rs") || file == "lib.rs";
    let mut paths = Vec::new();
    // `use` statements, with their groups.
    let mut rest = text;
    while let Some(at) = rest.find("use ") {
        let before = rest[..at].chars().next_back();
        rest = &rest[at + 4..];
        if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
            continue;
        }
        let Some(end) = rest.find(';') else { break };
        let tree: String = rest[..end].split_whitespace().collect::<Vec<_>>().join(" ");
        rest = &rest[end..];
        // A use tree has only paths, groups, globs and renames (not the words of a string).
        let tree_chars = |c: char| c.is_alphanumeric() || "_:{}, *".contains(c);
        if tree.chars().all(tree_chars) {
            paths.extend(expand(&[], &tree));
        }
    }
    // Paths written out in code: `crate::a::b`, `super::a`.
    for start in ["crate::", "super::"] {
        let mut from = 0;
        while let Some(i) = text[from..].find(start) {
            let at = from + i;
            from = at + start.len();
            if text[..at]
                .chars()
                .next_back()
                .is_some_and(|c| c.is_alphanumeric() || c == '_')
            {
                continue;
            }
            let path: String = text[at..]
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_' || *c == ':')
                .collect();
            paths.push(
                path.split("::")
                    .filter(|s| !s.is_empty())
                    .map(String::from)
                    .collect(),
            );
        }
    }
    let mut resolved = Vec::new();
    for p in paths {
        let Some(first) = p.first() else { continue };
        let parts: Vec<String> = match first.as_str() {
            "crate" => p[1..].to_vec(),
            "super" | "self" => {
                // `super` from `a/b.rs` (module a::b) is `a`; from `a/mod.rs` (module a) it is
                // the crate root; `self` is the module itself.
                let mut base = me.clone();
                let mut rest = &p[..];
                while let Some(seg) = rest.first() {
                    match seg.as_str() {
                        "super" => {
                            base.pop();
                        }
                        "self" => {}
                        _ => break,
                    }
                    rest = &rest[1..];
                }
                base.extend(rest.iter().cloned());
                base
            }
            _ => {
                // A child module of a folder module (`use tiles::X` in `frame/mod.rs`), never an
                // external crate.
                if !is_dir_module {
                    continue;
                }
                let mut q = me.clone();
                q.extend(p.iter().cloned());
                match file_of(files, &q) {
                    Some(t) if module_of(&t).len() > me.len() => q,
                    _ => continue,
                }
            }
        };
        resolved.push(parts);
    }
    resolved
}

/// The import edges between the files of `src`.
fn imports(files: &BTreeMap<String, String>) -> BTreeMap<String, BTreeSet<String>> {
    let mut edges: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for (file, text) in files {
        let targets = edges.entry(file.clone()).or_default();
        for parts in referenced_paths(files, file, &code(text)) {
            let Some(target) = file_of(files, &parts) else {
                continue;
            };
            let folder = target.strip_suffix("mod.rs");
            let own_folder = folder.is_some_and(|f| file.starts_with(f));
            if target != *file && !own_folder {
                targets.insert(target);
            }
        }
    }
    edges
}

/// The import circles: strongly connected components of more than one file (Tarjan).
fn circles(edges: &BTreeMap<String, BTreeSet<String>>) -> Vec<Vec<String>> {
    struct State<'a> {
        edges: &'a BTreeMap<String, BTreeSet<String>>,
        index: BTreeMap<&'a str, usize>,
        low: BTreeMap<&'a str, usize>,
        stack: Vec<&'a str>,
        on_stack: BTreeSet<&'a str>,
        out: Vec<Vec<String>>,
    }
    fn visit<'a>(s: &mut State<'a>, v: &'a str) {
        let i = s.index.len();
        s.index.insert(v, i);
        s.low.insert(v, i);
        s.stack.push(v);
        s.on_stack.insert(v);
        for w in s.edges.get(v).into_iter().flatten() {
            let w = w.as_str();
            if !s.index.contains_key(w) {
                visit(s, w);
                let lw = s.low[w];
                let lv = s.low.get_mut(v).expect("visited");
                *lv = (*lv).min(lw);
            } else if s.on_stack.contains(w) {
                let iw = s.index[w];
                let lv = s.low.get_mut(v).expect("visited");
                *lv = (*lv).min(iw);
            }
        }
        if s.low[v] == s.index[v] {
            let mut component = Vec::new();
            while let Some(w) = s.stack.pop() {
                s.on_stack.remove(w);
                component.push(w.to_string());
                if w == v {
                    break;
                }
            }
            if component.len() > 1 {
                component.sort();
                s.out.push(component);
            }
        }
    }
    let mut s = State {
        edges,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        on_stack: BTreeSet::new(),
        out: Vec::new(),
    };
    for v in edges.keys() {
        if !s.index.contains_key(v.as_str()) {
            visit(&mut s, v);
        }
    }
    s.out
}

fn renderer_sources() -> BTreeMap<String, String> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = BTreeMap::new();
    sources(&src, &src, &mut files);
    files
}

#[test]
fn no_import_circle_joins_the_renderer_files() {
    let files = renderer_sources();
    assert!(files.len() > 40, "found only {} files", files.len());
    let edges = imports(&files);
    let found = circles(&edges);
    let listing: Vec<String> = found.iter().map(|c| c.join(" ")).collect();
    assert!(found.is_empty(), "import circles:\n{}", listing.join("\n"));
}

#[test]
fn nothing_imports_lib_rs() {
    let files = renderer_sources();
    let edges = imports(&files);
    let importers: Vec<&String> = (edges.iter())
        .filter(|(_, targets)| targets.contains("lib.rs"))
        .map(|(file, _)| file)
        .collect();
    assert!(
        importers.is_empty(),
        "import from lib.rs (import from the defining module): {importers:?}"
    );
}

#[test]
fn lib_rs_defines_nothing() {
    let files = renderer_sources();
    let lib = code(&files["lib.rs"]);
    for line in lib.lines().map(str::trim).filter(|l| !l.is_empty()) {
        let allowed = line.starts_with("pub mod ")
            || line.starts_with("pub use ")
            || line.starts_with("#![")
            || line.starts_with("//");
        assert!(allowed, "lib.rs defines something: `{line}`");
    }
}

/// The checker itself, on a small tree with a circle and one without.
#[test]
fn the_checker_finds_a_circle_through_super_and_a_lib_re_export() {
    let tree = |files: &[(&str, &str)]| -> BTreeMap<String, String> {
        files
            .iter()
            .map(|(f, t)| (f.to_string(), t.to_string()))
            .collect()
    };
    // a/b.rs uses its folder's mod.rs (allowed); a/mod.rs uses its child (fine).
    let fine = tree(&[
        ("lib.rs", "pub mod a;\npub use a::X;\n"),
        ("a/mod.rs", "mod b;\nuse b::Y;\npub struct X;\n"),
        ("a/b.rs", "use super::X;\npub struct Y;\n"),
    ]);
    assert!(circles(&imports(&fine)).is_empty());
    // c.rs imports the re-export of lib.rs, which imports c.rs back; d.rs and e.rs use each
    // other through `crate::` and a written-out `super::` path.
    let bad = tree(&[
        (
            "lib.rs",
            "pub mod c;\npub mod d;\npub mod e;\npub use c::Z;\n",
        ),
        (
            "c.rs",
            "use crate::{d::D, Z};\n// use crate::e; (a comment is no import)\npub struct Z;\n",
        ),
        ("d.rs", "pub struct D(crate::e::E);\n"),
        (
            "e/mod.rs",
            "pub struct E;\nfn f() { let _ = super::d::D; }\n",
        ),
    ]);
    let mut found = circles(&imports(&bad));
    found.sort();
    let expected = [["c.rs", "lib.rs"], ["d.rs", "e/mod.rs"]];
    assert_eq!(
        found,
        expected.map(|c| c.map(String::from).to_vec()),
        "{found:?}"
    );
}
