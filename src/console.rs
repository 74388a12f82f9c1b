//! Standard output and standard error for the commands, with write errors handled.
//!
//! `println!` panics when stdout cannot be written (`> /dev/full`, a closed pipe), and a panic
//! in the middle of `--vary` loses the frames not yet written. Commands print through
//! [`Console`] instead: output is buffered, the first write error is remembered and later
//! writes are skipped, so the command finishes its real work (images, reports) either way.
//! At the end [`Console::finish`] tells what happened:
//!
//! - a reader that closed the pipe (`poxel … | head -1`) is not an error: the output simply
//!   ends, as it does for `head`'s other writers;
//! - any other failure (a full disk, an I/O error) is reported on stderr and the command exits
//!   with status 1, a runtime failure.
//!
//! Messages to stderr go through [`eprint_line`], which never panics: if stderr itself cannot
//! be written there is nowhere left to report to. A render's progress bar
//! ([`terminal_progress`]) is drawn only on a terminal.

use std::fmt::Display;
use std::io::{self, BufWriter, Write};
use std::process::ExitCode;

/// Buffered standard output that remembers its first write error.
pub struct Console {
    out: BufWriter<Box<dyn Write>>,
    error: Option<io::Error>,
}

impl Console {
    /// Standard output.
    pub fn stdout() -> Console {
        Console::to(Box::new(io::stdout()))
    }

    /// Output into `w` (tests use an in-memory or failing writer).
    pub fn to(w: Box<dyn Write>) -> Console {
        Console {
            out: BufWriter::new(w),
            error: None,
        }
    }

    /// Writes `text` and a newline, then flushes (a line is a unit a reader may act on, such
    /// as one JSON record per frame). Does nothing once a write has failed.
    pub fn line(&mut self, text: impl Display) {
        if self.error.is_some() {
            return;
        }
        let r = writeln!(self.out, "{text}").and_then(|()| self.out.flush());
        if let Err(e) = r {
            self.error = Some(e);
        }
    }

    /// Writes `text` as it is (no newline, no flush).
    pub fn text(&mut self, text: impl Display) {
        if self.error.is_some() {
            return;
        }
        if let Err(e) = write!(self.out, "{text}") {
            self.error = Some(e);
        }
    }

    /// Flushes and reports the outcome: `Ok` when everything was written or the reader closed
    /// the pipe, the error otherwise.
    pub fn finish(mut self) -> Result<(), io::Error> {
        if self.error.is_none() {
            if let Err(e) = self.out.flush() {
                self.error = Some(e);
            }
        }
        match self.error.take() {
            None => Ok(()),
            Some(e) if e.kind() == io::ErrorKind::BrokenPipe => Ok(()),
            Some(e) => Err(e),
        }
    }

    /// [`Console::finish`] folded into the command's exit code: a failed stdout turns success
    /// into status 1 (with a message), and leaves a failure status as it is.
    pub fn exit(self, code: ExitCode) -> ExitCode {
        match self.finish() {
            Ok(()) => code,
            Err(e) => {
                eprint_line(format_args!("error: cannot write to standard output: {e}"));
                if code == ExitCode::SUCCESS {
                    ExitCode::from(1)
                } else {
                    code
                }
            }
        }
    }
}

/// Writes `text` and a newline to stderr, ignoring failure (there is nowhere else to say it).
pub fn eprint_line(text: impl Display) {
    let mut err = io::stderr().lock();
    let _ = writeln!(err, "{text}");
}

/// A progress bar on stderr if stderr is a terminal (else `None`, so logs stay clean).
pub fn terminal_progress() -> Option<Box<dyn Fn(u64, u64) + Send + Sync>> {
    use std::io::IsTerminal;
    if !std::io::stderr().is_terminal() {
        return None;
    }
    let bar =
        indicatif::ProgressBar::with_draw_target(None, indicatif::ProgressDrawTarget::stderr());
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} tiles {elapsed} (eta {eta})")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    Some(Box::new(move |done, total| {
        bar.set_length(total);
        bar.set_position(done);
        if done == total {
            bar.finish_and_clear();
        }
    }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::{Arc, Mutex};

    /// A writer failing every write with `kind`.
    struct Failing(io::ErrorKind);
    impl Write for Failing {
        fn write(&mut self, _: &[u8]) -> io::Result<usize> {
            Err(io::Error::from(self.0))
        }
        fn flush(&mut self) -> io::Result<()> {
            Ok(())
        }
    }

    /// A writer into shared memory.
    #[derive(Clone, Default)]
    struct Shared(Arc<Mutex<Vec<u8>>>);
    impl Write for Shared {
        fn write(&mut self, b: &[u8]) -> io::Result<usize> {
            self.0.lock().unwrap().extend_from_slice(b);
            Ok(b.len())
        }
        fn flush(&mut self) -> io::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn lines_reach_the_writer_in_order() {
        let mem = Shared::default();
        let mut c = Console::to(Box::new(mem.clone()));
        c.line("a");
        c.text("b");
        c.line(1);
        assert!(c.finish().is_ok());
        assert_eq!(&*mem.0.lock().unwrap(), b"a\nb1\n");
    }

    #[test]
    fn a_closed_pipe_ends_quietly_and_other_errors_are_failures() {
        let mut c = Console::to(Box::new(Failing(io::ErrorKind::BrokenPipe)));
        c.line("x");
        c.line("y");
        assert!(c.finish().is_ok());
        let mut c = Console::to(Box::new(Failing(io::ErrorKind::StorageFull)));
        c.line("x");
        assert_eq!(c.finish().unwrap_err().kind(), io::ErrorKind::StorageFull);
        let c = Console::to(Box::new(Failing(io::ErrorKind::StorageFull)));
        let mut c = c;
        c.text("unflushed");
        assert_eq!(c.exit(ExitCode::SUCCESS), ExitCode::from(1));
    }
}
