//! Reading input files safely: only regular files, never more than a stated number of bytes.
//!
//! Every reader of user-named files (source files and their imports, `poxel compile FILE`, a
//! scene file, OBJ and MTL files) goes through [`read_regular_file`], so `/dev/zero` is an
//! error rather than an out-of-memory abort, and a FIFO is an error rather than a hang: the
//! metadata is checked before opening, the file is opened without blocking and checked again
//! once open (in case it was replaced in between).

use std::io::Read;
use std::path::Path;

/// The largest source file (`.pxl`) read: 64 MiB.
pub const MAX_SOURCE_BYTES: u64 = 64 << 20;

/// Why an input file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum InputError {
    /// Nothing at the path.
    #[error("`{path}` does not exist")]
    NotFound {
        /// The path as given.
        path: String,
    },
    /// The path names a directory.
    #[error("`{path}` is a directory")]
    Directory {
        /// The path as given.
        path: String,
    },
    /// The path names a device, FIFO or socket.
    #[error("`{path}` is not a regular file (a device, FIFO or socket)")]
    NotRegular {
        /// The path as given.
        path: String,
    },
    /// The file is larger than the reader accepts.
    #[error("`{path}` is larger than the limit of {limit} bytes ({} MiB)", limit >> 20)]
    TooLarge {
        /// The path as given.
        path: String,
        /// The limit in bytes.
        limit: u64,
    },
    /// Any other failure of the file system.
    #[error("cannot read `{path}`: {source}")]
    Io {
        /// The path as given.
        path: String,
        /// What the system said.
        source: std::io::Error,
    },
}

/// Checks that `meta` describes a regular file of at most `limit` bytes.
fn check(meta: &std::fs::Metadata, path: &Path, limit: u64) -> Result<(), InputError> {
    let shown = || path.display().to_string();
    if meta.is_dir() {
        return Err(InputError::Directory { path: shown() });
    }
    if !meta.is_file() {
        return Err(InputError::NotRegular { path: shown() });
    }
    if meta.len() > limit {
        return Err(InputError::TooLarge {
            path: shown(),
            limit,
        });
    }
    Ok(())
}

/// Opens the regular file at `path` (symbolic links followed) for reading, if it has at most
/// `limit` bytes: a directory, device, FIFO or socket, or a larger file, is an error. Never
/// blocks on a FIFO. Returns the file and its length (for readers that stream it, such as an
/// image decoder).
pub fn open_regular_file(path: &Path, limit: u64) -> Result<(std::fs::File, u64), InputError> {
    let io = |source: std::io::Error| io_error(path, source);
    check(&std::fs::metadata(path).map_err(io)?, path, limit)?;
    let mut options = std::fs::OpenOptions::new();
    options.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        // Opening a FIFO for reading blocks until a writer appears unless non-blocking.
        options.custom_flags(libc::O_NONBLOCK);
    }
    let file = options.open(path).map_err(io)?;
    // Checked again on the open file, in case the path was replaced in between.
    let meta = file.metadata().map_err(io)?;
    check(&meta, path, limit)?;
    Ok((file, meta.len()))
}

/// Reads the regular file at `path` (symbolic links followed), at most `limit` bytes: a
/// directory, device, FIFO or socket, or a larger file, is an error. Never blocks on a FIFO.
pub fn read_regular_file(path: &Path, limit: u64) -> Result<Vec<u8>, InputError> {
    let (file, len) = open_regular_file(path, limit)?;
    let mut bytes = Vec::with_capacity(len as usize);
    // The file may grow after the check: read one byte past the limit to notice.
    file.take(limit + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| io_error(path, e))?;
    if bytes.len() as u64 > limit {
        return Err(InputError::TooLarge {
            path: path.display().to_string(),
            limit,
        });
    }
    Ok(bytes)
}

/// An I/O failure on `path` as an [`InputError`] (a missing file is [`InputError::NotFound`]).
fn io_error(path: &Path, source: std::io::Error) -> InputError {
    let path = path.display().to_string();
    if source.kind() == std::io::ErrorKind::NotFound {
        InputError::NotFound { path }
    } else {
        InputError::Io { path, source }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regular_files_are_read_and_others_refused() {
        let dir = std::env::temp_dir().join(format!("poxel-input-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("a.pxl");
        std::fs::write(&f, b"0123456789").unwrap();
        assert_eq!(read_regular_file(&f, 10).unwrap(), b"0123456789");
        assert!(matches!(
            read_regular_file(&f, 9),
            Err(InputError::TooLarge { limit: 9, .. })
        ));
        assert!(matches!(
            read_regular_file(&dir, 10),
            Err(InputError::Directory { .. })
        ));
        assert!(matches!(
            read_regular_file(&dir.join("missing"), 10),
            Err(InputError::NotFound { .. })
        ));
        #[cfg(unix)]
        assert!(matches!(
            read_regular_file(Path::new("/dev/zero"), 10),
            Err(InputError::NotRegular { .. })
        ));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
