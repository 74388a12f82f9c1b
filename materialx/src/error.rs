//! What can go wrong importing a MaterialX document ([`ImportError`]), each with its place.

use std::fmt;
use std::path::PathBuf;

/// A place in a document: file, line and column (1-based).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Place {
    /// The file.
    pub file: PathBuf,
    /// Line (1-based).
    pub line: u32,
    /// Column (1-based).
    pub column: u32,
}

impl fmt::Display for Place {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}:{}", self.file.display(), self.line, self.column)
    }
}

/// One node or input the importer cannot translate, with where it is and why.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Problem {
    /// Where the element is.
    pub place: Place,
    /// The element's path in the document (`NG_marble1/noise1`).
    pub path: String,
    /// What is wrong (naming the category and the nodedef it resolved to, where there is one).
    pub message: String,
}

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: `{}`: {}", self.place, self.path, self.message)
    }
}

/// Why a document was not imported.
#[derive(Debug, thiserror::Error)]
pub enum ImportError {
    /// A file could not be read (`from`: the include that names it).
    #[error("{}: cannot read: {message}{}", file.display(), from.as_ref().map(|p| format!(" (included at {p})")).unwrap_or_default())]
    Read {
        /// The file.
        file: PathBuf,
        /// The `xi:include` naming it, for an included file.
        from: Option<Place>,
        /// The reason.
        message: String,
    },
    /// Not well-formed XML.
    #[error("{place}: {message}")]
    Xml {
        /// Where.
        place: Place,
        /// The parser's message.
        message: String,
    },
    /// Well-formed XML that is not a usable MaterialX document.
    #[error("{place}: {message}")]
    Invalid {
        /// Where.
        place: Place,
        /// What is wrong.
        message: String,
    },
    /// A document beyond the importer's limits.
    #[error("{}: {what}", file.display())]
    Limit {
        /// The file.
        file: PathBuf,
        /// Which limit.
        what: String,
    },
    /// Nodes or inputs that cannot be translated: all of them, not the first only.
    #[error("{}", problems.iter().map(|p| p.to_string()).collect::<Vec<_>>().join("\n"))]
    Unsupported {
        /// Each one.
        problems: Vec<Problem>,
    },
    /// No material of that name, or no material at all.
    #[error("{}: {message}", file.display())]
    NoMaterial {
        /// The document.
        file: PathBuf,
        /// What was looked for and what there is.
        message: String,
    },
}

impl ImportError {
    /// The first place the error names, if any (for diagnostics pointing into the file).
    pub fn place(&self) -> Option<&Place> {
        match self {
            ImportError::Xml { place, .. } | ImportError::Invalid { place, .. } => Some(place),
            ImportError::Unsupported { problems } => problems.first().map(|p| &p.place),
            ImportError::Read { from, .. } => from.as_ref(),
            ImportError::Limit { .. } | ImportError::NoMaterial { .. } => None,
        }
    }
}
