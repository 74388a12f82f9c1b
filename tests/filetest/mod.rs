//! The expected-output test runner both filetest trees share (`tests/compiler`,
//! `tests/optimizer`); `compiler/tests/filetests.rs` and `optimizer/tests/filetests.rs` say
//! what each case produces.
//!
//! # The case format
//!
//! A case is one `.pxl` file, valid poxel source from top to bottom:
//!
//! ```text
//! // What the case shows (plain comments).
//! // ; material: m                 <- directives: `// ; KEY: VALUE`, before the first check
//! // ; level: 2
//! shader f() { C = kd * 0.5; }     <- the source
//! material m = f();
//! // ; check: ir m                 <- the expected output: from the first `// ; check:` line
//! // function m {                     to the end, section titles as `// ; check: TITLE`,
//! //   field C: color                 every line of a section commented (`//` when empty)
//! // }
//! ```
//!
//! Which directives a tree takes, and what its sections are, is in its runner's header. A
//! directive a tree does not know is an error (a misspelt one would be silently ignored).
//! `POXEL_BLESS=1` rewrites every case's expected output with what is produced now.
#![allow(dead_code)]

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The line that starts a section of expected output.
const CHECK: &str = "// ; check:";
/// The prefix of a directive line.
const DIRECTIVE: &str = "// ; ";

/// One case file, split.
pub struct Case {
    /// The file name without `.pxl`.
    pub name: String,
    /// Everything before the expected output: the poxel source, directives included.
    pub source: String,
    /// The directives in order: `(key, value)`.
    pub directives: Vec<(String, String)>,
    /// The expected output, as written.
    pub expected: String,
}

impl Case {
    /// Splits `text` into source, directives and expected output.
    pub fn parse(name: &str, text: &str) -> Result<Case, String> {
        let mut source = String::new();
        let mut directives = Vec::new();
        let mut lines = text.lines().enumerate().peekable();
        while let Some((_, line)) = lines.next_if(|(_, l)| !l.starts_with(CHECK)) {
            if let Some(d) = line.strip_prefix(DIRECTIVE) {
                let (key, value) = d
                    .split_once(':')
                    .ok_or_else(|| format!("`{line}`: a directive is `// ; KEY: VALUE`"))?;
                directives.push((key.trim().to_string(), value.trim().to_string()));
            }
            source.push_str(line);
            source.push('\n');
        }
        let expected = lines.map(|(_, l)| format!("{l}\n")).collect();
        Ok(Case {
            name: name.to_string(),
            source,
            directives,
            expected,
        })
    }

    /// The value of the directive `key`, if given (the first one).
    pub fn get(&self, key: &str) -> Option<&str> {
        self.directives
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }

    /// The values of every directive `key`, in order.
    pub fn all<'c>(&'c self, key: &'c str) -> impl Iterator<Item = &'c str> + 'c {
        self.directives
            .iter()
            .filter(move |(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }

    /// An error if a directive's key is not one of `known`.
    pub fn check_keys(&self, known: &[&str]) -> Result<(), String> {
        match self
            .directives
            .iter()
            .find(|(k, _)| !known.contains(&k.as_str()))
        {
            Some((k, _)) => Err(format!(
                "unknown directive `{k}`; this tree takes: {}",
                known.join(", ")
            )),
            None => Ok(()),
        }
    }
}

/// The output of a case as it is compared: sections of text under titles.
#[derive(Default)]
pub struct Output {
    text: String,
}

impl Output {
    /// Starts a section titled `title`.
    pub fn section(&mut self, title: &str) {
        let _ = writeln!(self.text, "{CHECK} {title}");
    }

    /// Adds `text` to the current section, every line commented.
    pub fn lines(&mut self, text: &str) {
        for l in text.lines() {
            if l.is_empty() {
                self.text.push_str("//\n");
            } else {
                let _ = writeln!(self.text, "// {l}");
            }
        }
    }

    /// The output in the case format.
    pub fn text(&self) -> &str {
        &self.text
    }
}

/// Runs every `.pxl` case in `dir` (at least `min_cases` of them) through `produce` and
/// compares the output with the expected one, or with `POXEL_BLESS=1` writes it as the new
/// expectation. Panics listing every case that differs or fails.
pub fn run(dir: &Path, min_cases: usize, produce: impl Fn(&Case) -> Result<Output, String>) {
    let bless = std::env::var("POXEL_BLESS").is_ok_and(|v| v == "1");
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "pxl"))
        .collect();
    files.sort();
    assert!(
        files.len() >= min_cases,
        "expected at least {min_cases} cases in {}",
        dir.display()
    );
    let mut failures = Vec::new();
    for path in files {
        let name = path.file_stem().unwrap().to_string_lossy().into_owned();
        let text = std::fs::read_to_string(&path).unwrap();
        let result = Case::parse(&name, &text).and_then(|case| {
            let got = produce(&case)?;
            if bless {
                std::fs::write(&path, format!("{}{}", case.source, got.text()))
                    .map_err(|e| e.to_string())
            } else if got.text() != case.expected {
                Err(format!(
                    "output differs\n--- expected\n{}--- got\n{}",
                    case.expected,
                    got.text()
                ))
            } else {
                Ok(())
            }
        });
        if let Err(e) = result {
            failures.push(format!("=== {}: {e}", path.display()));
        }
    }
    assert!(
        failures.is_empty(),
        "{}\n(re-bless with POXEL_BLESS=1)",
        failures.join("\n")
    );
}
