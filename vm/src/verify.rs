//! The verifier (skeleton: the `verify` helper fills in the checks).
use crate::program::Program;
use thiserror::Error;

/// Why a program was rejected: the op index (if any) and the reason.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("op {op:?}: {reason}")]
pub struct VerifyError {
    /// Index of the offending op, `None` for program-level problems.
    pub op: Option<usize>,
    /// What is wrong.
    pub reason: String,
}

/// A program that passed [`verify`]: the interpreter runs only these.
#[derive(Clone, Debug)]
pub struct VerifiedProgram {
    program: Program,
    max_depth: usize,
}

impl VerifiedProgram {
    /// The verified program.
    pub fn program(&self) -> &Program {
        &self.program
    }
    /// The deepest nesting of `if`/`loop` in the code.
    pub fn max_depth(&self) -> usize {
        self.max_depth
    }
}

/// Checks `program` and returns it as a [`VerifiedProgram`].
pub fn verify(program: Program) -> Result<VerifiedProgram, VerifyError> {
    let mut depth = 0usize;
    let mut max_depth = 0;
    for op in &program.code {
        match op {
            crate::Op::If { .. } | crate::Op::Loop { .. } => {
                depth += 1;
                max_depth = max_depth.max(depth);
            }
            crate::Op::EndIf {} | crate::Op::EndLoop { .. } => depth = depth.saturating_sub(1),
            _ => {}
        }
    }
    Ok(VerifiedProgram { program, max_depth })
}
