//! [`OutputTarget`]: an output path checked before any work is done — format, directory
//! (created if missing, and writable), the kind of file already there — and compared by file
//! identity with the inputs of the render, so that no output overwrites an input.

use super::temp::TempOutput;
use super::Format;
use crate::error::SceneError;
use std::io::ErrorKind;
use std::path::{Path, PathBuf};

/// An output file that can be written: its format is known, its directory exists and accepts
/// new files, and nothing but a regular, writable file is in its place.
#[derive(Clone, Debug)]
pub struct OutputTarget {
    /// The path as the user gave it (for messages).
    pub path: PathBuf,
    /// The file format, from the extension.
    pub format: Format,
    /// The file written: `path` itself. A symbolic link there is replaced by the new file (the
    /// temporary file is renamed onto the link's path, as `install`, `rsync` and atomic-save
    /// editors do), so the file it pointed to is never written.
    file: PathBuf,
    /// The directory the file is in.
    dir: PathBuf,
}

/// What makes two paths the same file: device and inode where the file exists, else the
/// canonical path (symbolic links and `..` resolved, as far as the path exists).
#[derive(Clone, Debug)]
struct FileIdentity {
    canonical: PathBuf,
    inode: Option<(u64, u64)>,
}

impl FileIdentity {
    fn of(path: &Path) -> FileIdentity {
        let canonical = std::fs::canonicalize(path).unwrap_or_else(|_| {
            // A file not there yet: its directory's canonical path and its name.
            match (path.parent(), path.file_name()) {
                (Some(dir), Some(name)) => std::fs::canonicalize(dir_or_dot(dir))
                    .map(|d| d.join(name))
                    .unwrap_or_else(|_| path.to_path_buf()),
                _ => path.to_path_buf(),
            }
        });
        FileIdentity {
            canonical,
            inode: inode(path),
        }
    }

    fn same(&self, other: &FileIdentity) -> bool {
        match (self.inode, other.inode) {
            (Some(a), Some(b)) => a == b,
            _ => self.canonical == other.canonical,
        }
    }
}

#[cfg(unix)]
fn inode(path: &Path) -> Option<(u64, u64)> {
    use std::os::unix::fs::MetadataExt;
    std::fs::metadata(path).ok().map(|m| (m.dev(), m.ino()))
}

#[cfg(not(unix))]
fn inode(_: &Path) -> Option<(u64, u64)> {
    None
}

/// `dir`, or `.` for the empty parent of a bare file name.
fn dir_or_dot(dir: &Path) -> &Path {
    if dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        dir
    }
}

/// An error message if what is at `path` cannot be replaced by an output file: nothing, a
/// regular writable file or a symbolic link (the link itself, which the rename of a temporary
/// file replaces) may be there, not a directory, device, FIFO, socket or read-only file. A
/// missing directory on the way is no error here: making the directory reports it. The one
/// check of an output's place, for images ([`OutputTarget::prepare`]) and any other file a
/// command writes with [`super::write_atomically`].
pub fn check_replaceable(path: &Path) -> Result<(), String> {
    match std::fs::symlink_metadata(path) {
        Ok(m) if m.file_type().is_symlink() => Ok(()),
        Ok(m) if m.is_dir() => Err("is a directory".into()),
        Ok(m) if !m.is_file() => {
            Err("is not a regular file (a device, FIFO or socket); write to a file".into())
        }
        Ok(m) if m.permissions().readonly() => Err("the file is read-only".into()),
        Ok(_) => Ok(()),
        Err(e) if matches!(e.kind(), ErrorKind::NotFound | ErrorKind::NotADirectory) => Ok(()),
        Err(e) => Err(e.to_string()),
    }
}

impl OutputTarget {
    /// Checks `path` as an output: a `.png` or `.exr` name; not a directory, device, FIFO or
    /// read-only file (a symbolic link is replaced, whatever it points to); its directory
    /// created if missing and able to take a new file (tried with a temporary file, removed at
    /// once).
    pub fn prepare(path: &Path) -> Result<OutputTarget, SceneError> {
        let format = Format::of(path)?;
        let bad = |message: String| SceneError::Output {
            path: path.to_path_buf(),
            message,
        };
        if path.file_name().is_none() {
            return Err(bad("not a file name".into()));
        }
        check_replaceable(path).map_err(bad)?;
        let file = path.to_path_buf();
        let dir = dir_or_dot(file.parent().unwrap_or(Path::new("."))).to_path_buf();
        std::fs::create_dir_all(&dir)
            .map_err(|e| bad(format!("cannot create directory {}: {e}", dir.display())))?;
        // The one reliable test of "can a file be made here" (permissions, read-only file
        // systems, ACLs): make one.
        drop(TempOutput::create(&dir, &file)?);
        Ok(OutputTarget {
            path: path.to_path_buf(),
            format,
            file,
            dir,
        })
    }

    /// The file written: the path given (a symbolic link there is replaced).
    pub fn file(&self) -> &Path {
        &self.file
    }

    /// The directory the file is written in (the temporary file is made there too).
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// An error if the target is the same file as one of `inputs` (compared by identity, so a
    /// symbolic link, a hard link or `./a/../a.png` is caught: a link to an input would not
    /// overwrite it, but replacing it is most likely not what was meant).
    pub fn refuse_inputs<'a>(
        &self,
        inputs: impl IntoIterator<Item = &'a Path>,
    ) -> Result<(), SceneError> {
        let me = FileIdentity::of(&self.file);
        for input in inputs {
            if me.same(&FileIdentity::of(input)) {
                return Err(SceneError::OutputIsInput {
                    path: self.path.clone(),
                    input: input.to_path_buf(),
                });
            }
        }
        Ok(())
    }
}
