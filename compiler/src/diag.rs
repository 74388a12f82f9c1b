//! Diagnostics: spans into source files, errors with labels, notes and hints, rendered with
//! ariadne (file, line, column, the offending span underlined).

use std::fmt;
use std::sync::Arc;

/// A byte range in one source file of a [`SourceMap`].
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, Default)]
pub struct Span {
    /// Index of the file in the source map.
    pub file: u32,
    /// First byte.
    pub start: u32,
    /// One past the last byte.
    pub end: u32,
}

impl Span {
    /// No position (errors about the API call or the command line, not about source text).
    pub const NOWHERE: Span = Span {
        file: u32::MAX,
        start: 0,
        end: 0,
    };
    /// A span of `file` covering `start..end`.
    pub fn new(file: u32, start: usize, end: usize) -> Span {
        Span {
            file,
            start: start as u32,
            end: end.max(start) as u32,
        }
    }
    /// The smallest span covering both (same file assumed).
    pub fn to(self, other: Span) -> Span {
        Span {
            file: self.file,
            start: self.start.min(other.start),
            end: self.end.max(other.end),
        }
    }
}

/// One source file: its display name and text.
#[derive(Clone, Debug)]
pub struct SourceFile {
    /// The name shown in diagnostics (a path or `<std>/x.pxl`).
    pub name: String,
    /// The text.
    pub text: Arc<str>,
    /// For text decoded from a string of another file (a TOML string with escapes): that
    /// file and the string's bytes there. Diagnostics point at the string.
    pub decoded_from: Option<(u32, std::ops::Range<u32>)>,
    /// The byte offset of each line's start (the first is 0).
    line_starts: Arc<[u32]>,
}

/// The files a session has seen, indexed by [`Span::file`].
#[derive(Clone, Debug, Default)]
pub struct SourceMap {
    /// The files.
    pub files: Vec<SourceFile>,
}

impl SourceMap {
    /// Adds a file and returns its index.
    pub fn add(&mut self, name: &str, text: &str) -> u32 {
        let line_starts = std::iter::once(0)
            .chain(
                text.bytes()
                    .enumerate()
                    .filter(|&(_, b)| b == b'\n')
                    .map(|(i, _)| i as u32 + 1),
            )
            .collect();
        self.files.push(SourceFile {
            name: name.to_string(),
            text: Arc::from(text),
            decoded_from: None,
            line_starts,
        });
        (self.files.len() - 1) as u32
    }
    /// Marks file `id` as text decoded from the bytes `range` of file `from` (see
    /// [`SourceFile::decoded_from`]).
    pub fn map_to(&mut self, id: u32, from: u32, range: std::ops::Range<usize>) {
        if let Some(f) = self.files.get_mut(id as usize) {
            f.decoded_from = Some((from, range.start as u32..range.end as u32));
        }
    }
    /// The 1-based line and column (in characters) of a byte offset.
    pub fn line_col(&self, file: u32, offset: u32) -> (usize, usize) {
        let Some(f) = self.files.get(file as usize) else {
            return (1, 1);
        };
        let off = (offset as usize).min(f.text.len());
        // The line is found by binary search: one diagnostic costs the length of its line.
        let line = f.line_starts.partition_point(|&s| s as usize <= off);
        let line_start = f.line_starts[line - 1] as usize;
        let col = String::from_utf8_lossy(&f.text.as_bytes()[line_start..off])
            .chars()
            .count()
            + 1;
        (line, col)
    }
}

/// How serious a diagnostic is.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum Severity {
    /// Compilation fails.
    Error,
    /// Compilation goes on.
    Warning,
}

/// One error or warning.
#[derive(Clone, Debug, PartialEq)]
pub struct Diagnostic {
    /// Error or warning.
    pub severity: Severity,
    /// The headline, e.g. "unknown field `Nx`".
    pub message: String,
    /// Where, with a label saying what was found or expected.
    pub span: Span,
    /// The label under the span.
    pub label: String,
    /// Further spans with labels (e.g. the earlier definition).
    pub secondary: Vec<(Span, String)>,
    /// A hint ("help: …").
    pub help: Option<String>,
    /// A note ("note: …").
    pub note: Option<String>,
}

impl Diagnostic {
    /// An error at `span` with headline `message` and label `label`.
    pub fn error(span: Span, message: impl Into<String>, label: impl Into<String>) -> Diagnostic {
        Diagnostic {
            severity: Severity::Error,
            message: message.into(),
            span,
            label: label.into(),
            secondary: Vec::new(),
            help: None,
            note: None,
        }
    }
    /// A warning at `span` with headline `message` and label `label` (compilation goes on).
    pub fn warning(span: Span, message: impl Into<String>, label: impl Into<String>) -> Diagnostic {
        Diagnostic {
            severity: Severity::Warning,
            ..Diagnostic::error(span, message, label)
        }
    }
    /// Adds a hint.
    pub fn with_help(mut self, help: impl Into<String>) -> Diagnostic {
        self.help = Some(help.into());
        self
    }
    /// Adds a note.
    pub fn with_note(mut self, note: impl Into<String>) -> Diagnostic {
        self.note = Some(note.into());
        self
    }
    /// Adds a secondary labelled span.
    pub fn with_secondary(mut self, span: Span, label: impl Into<String>) -> Diagnostic {
        self.secondary.push((span, label.into()));
        self
    }
}

/// A place in a source file, as diagnostics show it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Location {
    /// The file's name (a path, a name given to source text, or `<std>/x.pxl`).
    pub file: String,
    /// The 1-based line.
    pub line: usize,
    /// The 1-based column, in characters.
    pub column: usize,
}

/// A batch of diagnostics with the sources they point into. `Display` renders them with
/// ariadne (colour only when stderr is a terminal); [`Diagnostics::render`] chooses.
#[derive(Clone, Debug, Default)]
pub struct Diagnostics {
    /// The diagnostics, in the order found.
    pub items: Vec<Diagnostic>,
    sources: SourceMap,
}

impl Diagnostics {
    /// Diagnostics over `sources`.
    pub fn new(items: Vec<Diagnostic>, sources: &SourceMap) -> Diagnostics {
        Diagnostics {
            items,
            sources: sources.clone(),
        }
    }
    /// One error without a source position (e.g. an unknown material asked for by API).
    pub fn message(message: impl Into<String>) -> Diagnostics {
        Diagnostics {
            items: vec![Diagnostic::error(Span::NOWHERE, message, "")],
            sources: SourceMap::default(),
        }
    }
    /// True if any item is an error.
    pub fn has_errors(&self) -> bool {
        self.items.iter().any(|d| d.severity == Severity::Error)
    }
    /// True if there is no item.
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }
    /// The number of items.
    pub fn len(&self) -> usize {
        self.items.len()
    }
    /// The source map the spans point into.
    pub fn sources(&self) -> &SourceMap {
        &self.sources
    }
    /// Where the first error is shown, as rendering shows it: the file's name, the 1-based
    /// line and column (text decoded from a string of another file at that string). `None`
    /// for an error without a source position (or no error).
    pub fn location(&self) -> Option<Location> {
        let d = self.items.iter().find(|d| d.severity == Severity::Error)?;
        if self.sources.files.is_empty() || d.span.file == Span::NOWHERE.file {
            return None;
        }
        let (file, range) = resolve(d.span, &self.sources);
        let (line, column) = self.sources.line_col(file as u32, range.start as u32);
        Some(Location {
            file: self.sources.files[file].name.clone(),
            line,
            column,
        })
    }
    /// Renders every item, with colour if `color`.
    pub fn render(&self, color: bool) -> String {
        let mut out = Vec::new();
        // The files the items point into, each indexed once for all items.
        let mut used: Vec<usize> = Vec::new();
        for d in &self.items {
            for span in std::iter::once(&d.span).chain(d.secondary.iter().map(|(s, _)| s)) {
                if self.sources.files.is_empty() || span.file == Span::NOWHERE.file {
                    continue;
                }
                used.push(resolve(*span, &self.sources).0);
            }
        }
        used.sort_unstable();
        used.dedup();
        let mut cache = ariadne::sources(used.into_iter().map(|i| {
            (
                FileKey {
                    index: i,
                    name: self.sources.files[i].name.clone(),
                },
                self.sources.files[i].text.clone(),
            )
        }));
        for d in &self.items {
            render_one(d, &self.sources, color, &mut cache, &mut out);
        }
        String::from_utf8_lossy(&out).into_owned()
    }
}

impl fmt::Display for Diagnostics {
    /// Renders every item, in colour only when stderr is a terminal and `NO_COLOR` is unset
    /// (use [`Diagnostics::render`] to choose).
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        use std::io::IsTerminal;
        let color = std::io::stderr().is_terminal() && std::env::var_os("NO_COLOR").is_none();
        f.write_str(&self.render(color))
    }
}

impl std::error::Error for Diagnostics {}

/// A file of the ariadne cache: shown by name, told apart by index (names may repeat).
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
struct FileKey {
    index: usize,
    name: String,
}

impl fmt::Display for FileKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.name)
    }
}

/// The file and byte range a span is shown at: text decoded from a string of another file is
/// shown at that string.
fn resolve(span: Span, sources: &SourceMap) -> (usize, std::ops::Range<usize>) {
    let (file, range) = clamp(span, sources);
    match &sources.files[file].decoded_from {
        Some((from, r)) if (*from as usize) < sources.files.len() => {
            clamp(Span::new(*from, r.start as usize, r.end as usize), sources)
        }
        _ => (file, range),
    }
}

fn clamp(span: Span, sources: &SourceMap) -> (usize, std::ops::Range<usize>) {
    let file = (span.file as usize).min(sources.files.len().saturating_sub(1));
    let len = sources.files.get(file).map_or(0, |f| f.text.len());
    let text = sources.files.get(file).map_or("", |f| &f.text[..]);
    let mut start = (span.start as usize).min(len);
    while !text.is_char_boundary(start) {
        start -= 1;
    }
    let mut end = (span.end as usize).clamp(start, len);
    while !text.is_char_boundary(end) {
        end += 1;
    }
    (file, start..end)
}

fn render_one(
    d: &Diagnostic,
    sources: &SourceMap,
    color: bool,
    cache: &mut impl ariadne::Cache<FileKey>,
    out: &mut Vec<u8>,
) {
    use ariadne::{Config, IndexType, Label, Report, ReportKind};
    if sources.files.is_empty() || d.span.file == Span::NOWHERE.file {
        let kind = match d.severity {
            Severity::Error => "error",
            Severity::Warning => "warning",
        };
        out.extend_from_slice(format!("{kind}: {}\n", d.message).as_bytes());
        if let Some(h) = &d.help {
            out.extend_from_slice(format!("help: {h}\n").as_bytes());
        }
        return;
    }
    let kind = match d.severity {
        Severity::Error => ReportKind::Error,
        Severity::Warning => ReportKind::Warning,
    };
    let (file, range) = resolve(d.span, sources);
    let key = |i: usize| FileKey {
        index: i,
        name: sources.files[i].name.clone(),
    };
    let name = |i: usize| sources.files[i].name.clone();
    let (line, col) = sources.line_col(file as u32, range.start as u32);
    let mut report = Report::build(kind, (key(file), range.clone()))
        .with_config(
            Config::default()
                .with_color(color)
                .with_index_type(IndexType::Byte),
        )
        .with_message(format!("{} ({}:{}:{})", d.message, name(file), line, col));
    let mut label = Label::new((key(file), range));
    if !d.label.is_empty() {
        label = label.with_message(&d.label);
    }
    report = report.with_label(label);
    for (span, text) in &d.secondary {
        let (f, r) = resolve(*span, sources);
        report = report.with_label(Label::new((key(f), r)).with_message(text));
    }
    if let Some(h) = &d.help {
        report = report.with_help(h);
    }
    if let Some(n) = &d.note {
        report = report.with_note(n);
    }
    if let Some(decoded) = sources.files.get(d.span.file as usize) {
        if decoded.decoded_from.is_some() {
            let (_, c) = sources.line_col(d.span.file, d.span.start);
            report = report.with_note(format!(
                "the string has escape sequences, so this points at its start; the error is at column {c} of its text `{}`",
                decoded.text
            ));
        }
    }
    if report.finish().write(&mut *cache, &mut *out).is_err() {
        out.extend_from_slice(format!("error: {}\n", d.message).as_bytes());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_location_is_the_first_errors_as_rendered() {
        let mut session = crate::Session::new();
        let d = session
            .add_source(
                "shaders/a.pxl",
                "material ok = lambert();\nmaterial m =\n  lamber();",
            )
            .unwrap_err();
        let at = d.location().expect("a source position");
        assert_eq!(at.file, "shaders/a.pxl");
        assert_eq!((at.line, at.column), (3, 3));
        assert!(d.render(false).contains("(shaders/a.pxl:3:3)"));
        assert_eq!(Diagnostics::message("no such material").location(), None);
    }
}
