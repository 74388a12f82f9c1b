//! `poxel verify` and `poxel disasm`: bytecode in the VM's text format (what `poxel compile
//! --emit bytecode` prints, or what an embedder or fuzzer writes) checked by the verifier, or
//! printed back in canonical form.
//!
//! Both read the file as untrusted input: a regular file of at most [`MAX_PROGRAM_TEXT`]
//! bytes, UTF-8, with at least one line that is not blank or a comment (an empty file is not
//! a program, though it parses as one that does nothing). Syntax errors and rejections name
//! the file and line; exit status 2.
//! What they print of the file (its name, text quoted in a message) has its control
//! characters escaped as the listing escapes them in names, so no escape sequence from the
//! file reaches the terminal.

use crate::console::{eprint_line, Console};
use poxel_vm::text::{escape_controls, parse_program_with_lines, ParsedProgram, VERSION};
use poxel_vm::{verify, VerifiedProgram, VerifyError};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// The largest program text read (a program of the VM's maximum size prints well below it).
pub const MAX_PROGRAM_TEXT: u64 = 256 << 20;

/// Arguments of `poxel verify`.
#[derive(clap::Args)]
pub struct VerifyArgs {
    /// The program text file.
    pub file: PathBuf,
    /// Print the verdict as one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
}

/// Arguments of `poxel disasm`.
#[derive(clap::Args)]
pub struct DisasmArgs {
    /// The program text file.
    pub file: PathBuf,
}

/// Why a program file was not accepted.
#[derive(Debug, thiserror::Error)]
pub enum ProgramFileError {
    /// The file could not be read, is not a regular file, is too large or is not UTF-8.
    #[error("{message}")]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        message: String,
    },
    /// The text has no line that is not blank or a comment.
    #[error(
        "{}: no program: the file is empty or holds only comments (program text starts with \
         the header `.poxel {VERSION}`)",
        path.display()
    )]
    Empty {
        /// The file.
        path: PathBuf,
    },
    /// A syntax error in the text.
    #[error("{}:{}: {}", path.display(), error.line, error.message)]
    Syntax {
        /// The file.
        path: PathBuf,
        /// The parser's error.
        error: poxel_vm::text::TextError,
    },
    /// The program parsed but the verifier rejected it.
    #[error("{}{}: rejected: {error}", path.display(), line.map(|l| format!(":{l}")).unwrap_or_default())]
    Rejected {
        /// The file.
        path: PathBuf,
        /// The line of the offending op, if the rejection names one.
        line: Option<usize>,
        /// The verifier's reason.
        error: VerifyError,
    },
}

/// Reads `path` as program text (a regular file, at most [`MAX_PROGRAM_TEXT`] bytes).
fn read_text(path: &Path) -> Result<String, ProgramFileError> {
    let fail = |message: String| ProgramFileError::Read {
        path: path.to_path_buf(),
        message,
    };
    let bytes = poxel_compiler::input::read_regular_file(path, MAX_PROGRAM_TEXT)
        .map_err(|e| fail(e.to_string()))?;
    String::from_utf8(bytes).map_err(|e| {
        fail(format!(
            "{}: not UTF-8 text (invalid byte at offset {})",
            path.display(),
            e.utf8_error().valid_up_to()
        ))
    })
}

/// True if a line is not blank or a comment. The parser takes an empty text as the program
/// that does nothing, which the verifier accepts; an empty file given to check is a mistake
/// (a truncated or never written file), not that program.
fn has_content(text: &str) -> bool {
    text.lines()
        .map(str::trim)
        .any(|line| !line.is_empty() && !line.starts_with(';'))
}

/// Parses the program text of `path`.
pub fn parse_file(path: &Path) -> Result<ParsedProgram, ProgramFileError> {
    let text = read_text(path)?;
    if !has_content(&text) {
        return Err(ProgramFileError::Empty {
            path: path.to_path_buf(),
        });
    }
    parse_program_with_lines(&text).map_err(|error| ProgramFileError::Syntax {
        path: path.to_path_buf(),
        error,
    })
}

/// Parses and verifies the program text of `path`.
pub fn verify_file(path: &Path) -> Result<VerifiedProgram, ProgramFileError> {
    let parsed = parse_file(path)?;
    verify(parsed.program.clone()).map_err(|error| ProgramFileError::Rejected {
        path: path.to_path_buf(),
        line: parsed.line_of_error(&error),
        error,
    })
}

/// The verdict on a verified program, as `poxel verify` prints it.
pub fn summary(path: &Path, v: &VerifiedProgram) -> String {
    let p = v.program();
    let services = p.services().names();
    // Only a program with a prologue says so: the summary of the others is unchanged.
    let prologue = match p.prologue.len() {
        0 => String::new(),
        n => format!(
            "; prologue: {n} ops once per parameter block, {} uniform registers",
            v.uniform_registers().len()
        ),
    };
    format!(
        "{}: ok: {} ops, {} registers ({} fields, {} constants), {} textures; at most {} op \
         runs per packet, control depth {}; services: {}{}",
        path.display(),
        p.code.len(),
        p.regs.len(),
        p.fields.len(),
        p.consts.len(),
        p.textures.len(),
        v.cost_bound(),
        v.max_depth(),
        if services.is_empty() {
            "none".to_string()
        } else {
            services.join(", ")
        },
        prologue
    )
}

/// The verdict as one JSON object.
pub fn summary_json(path: &Path, verdict: &Result<VerifiedProgram, ProgramFileError>) -> String {
    let json = match verdict {
        Ok(v) => {
            let p = v.program();
            serde_json::json!({
                "file": path.display().to_string(),
                "ok": true,
                "ops": p.code.len(),
                "prologue_ops": p.prologue.len(),
                "uniform_registers": v.uniform_registers().len(),
                "registers": p.regs.len(),
                "constants": p.consts.len(),
                "textures": p.textures,
                "cost_bound": v.cost_bound(),
                "max_depth": v.max_depth(),
                "services": p.services().names(),
                "fields": p.fields.iter().map(|f| serde_json::json!({
                    "name": f.name,
                    "type": f.ty.name(),
                    "reg": f.reg.0,
                    "read": f.read,
                    "written": f.written,
                })).collect::<Vec<_>>(),
            })
        }
        Err(e) => {
            let (line, op, prologue) = match e {
                ProgramFileError::Syntax { error, .. } => (Some(error.line), None, false),
                ProgramFileError::Rejected { line, error, .. } => (*line, error.op, error.prologue),
                ProgramFileError::Read { .. } | ProgramFileError::Empty { .. } => {
                    (None, None, false)
                }
            };
            serde_json::json!({
                "file": path.display().to_string(),
                "ok": false,
                "line": line,
                "op": op,
                // `op` counts in the prologue's ops when this is set.
                "in_prologue": prologue,
                "error": e.to_string(),
            })
        }
    };
    json.to_string()
}

/// Runs `poxel verify`.
pub fn run_verify(args: VerifyArgs) -> ExitCode {
    let mut console = Console::stdout();
    let verdict = verify_file(&args.file);
    let code = match &verdict {
        Ok(_) => ExitCode::SUCCESS,
        Err(_) => ExitCode::from(2),
    };
    match (&verdict, args.json) {
        // JSON strings escape control characters themselves.
        (_, true) => console.line(summary_json(&args.file, &verdict)),
        (Ok(v), false) => console.line(escape_controls(&summary(&args.file, v))),
        (Err(e), false) => print_error("error", e),
    }
    console.exit(code)
}

/// Prints `e` on stderr after `label`, its control characters escaped.
fn print_error(label: &str, e: &ProgramFileError) {
    eprint_line(format_args!("{label}: {}", escape_controls(&e.to_string())));
}

/// Runs `poxel disasm`: the canonical listing (every program that parses prints, verified or
/// not; a program the verifier rejects gets a warning on stderr).
pub fn run_disasm(args: DisasmArgs) -> ExitCode {
    let mut console = Console::stdout();
    let parsed = match parse_file(&args.file) {
        Ok(p) => p,
        Err(e) => {
            print_error("error", &e);
            return console.exit(ExitCode::from(2));
        }
    };
    console.text(&parsed.program);
    if let Err(error) = verify(parsed.program.clone()) {
        let rejected = ProgramFileError::Rejected {
            path: args.file.clone(),
            line: parsed.line_of_error(&error),
            error,
        };
        print_error("warning", &rejected);
    }
    console.exit(ExitCode::SUCCESS)
}
