//! The text format (skeleton: the `verify` helper writes the full printer and parser).
use crate::program::Program;
use std::fmt;

/// Writes `program` in the text format.
pub fn write_program(program: &Program, f: &mut fmt::Formatter<'_>) -> fmt::Result {
    for (i, op) in program.code.iter().enumerate() {
        writeln!(f, "{i:4}: {op}")?;
    }
    Ok(())
}
