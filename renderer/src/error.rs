//! [`SceneError`]: everything that can go wrong between a scene file and a finished image.

use std::path::PathBuf;
use thiserror::Error;

/// An error loading a scene, compiling its materials, rendering or writing the image.
///
/// Every variant names the file it concerns (and the line where one is known), so the CLI can
/// print it as is. All are bad input (exit status 2) but [`SceneError::Write`] and
/// [`SceneError::OutOfMemory`], runtime failures, and [`SceneError::Unverified`], a compiler
/// bug (status 1; see [`SceneError::is_runtime_failure`]).
#[derive(Debug, Error)]
pub enum SceneError {
    /// A MaterialX document could not be imported (its file, line and column are in the
    /// message).
    #[error("{0}")]
    MaterialX(#[from] poxel_materialx::ImportError),
    /// A file could not be read.
    #[error("{}: cannot read: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// An input file (scene, OBJ, MTL, shader file) is missing, not a regular file, or larger
    /// than its limit.
    #[error(transparent)]
    Input(#[from] poxel_compiler::input::InputError),
    /// The scene file is not valid TOML or does not match the scene schema.
    #[error("{}:{line}:{column}: {message}", path.display())]
    Syntax {
        /// The scene file.
        path: PathBuf,
        /// 1-based line of the error.
        line: usize,
        /// 1-based column of the error.
        column: usize,
        /// What the TOML parser or schema said.
        message: String,
    },
    /// A value in the scene is out of range (NaN, infinite, negative size, …).
    #[error("{}: {field}: {message}", path.display())]
    Invalid {
        /// The scene file.
        path: PathBuf,
        /// Where in the scene (`camera.fov`, `objects[2].radius`, …).
        field: String,
        /// What is wrong.
        message: String,
    },
    /// An OBJ or MTL file could not be loaded.
    #[error("{}: cannot load OBJ/MTL: {message}", path.display())]
    Mesh {
        /// The file.
        path: PathBuf,
        /// What tobj reported, or what was wrong with the data.
        message: String,
    },
    /// A texture that a material needs does not exist or does not decode.
    #[error("{}: cannot load texture: {message}", path.display())]
    Texture {
        /// The image file.
        path: PathBuf,
        /// Why.
        message: String,
    },
    /// A material's shader did not compile.
    #[error("material `{material}`: {message}")]
    Material {
        /// The scene's material name.
        material: String,
        /// The compiler's diagnostics, rendered.
        message: String,
    },
    /// A material's compiled program does not verify: a bug in the compiler, not in the
    /// input (a failure, status 1).
    #[error(
        "material `{material}`: the compiled program does not verify (a compiler bug): {source}"
    )]
    Unverified {
        /// The scene's material name.
        material: String,
        /// What the verifier found.
        source: poxel_vm::VerifyError,
    },
    /// The render would need more memory than the limit (`--memory-limit`); nothing was
    /// allocated for the item named.
    #[error(
        "{}: the scene needs about {} ({what}), more than the memory limit of {}; raise \
         --memory-limit or make the scene smaller",
        path.display(),
        crate::units::Size(*needed),
        crate::units::Size(*limit)
    )]
    MemoryLimit {
        /// The file the item comes from (the scene, an OBJ or a texture).
        path: PathBuf,
        /// Estimated bytes: what is held so far plus the item.
        needed: u64,
        /// The limit in bytes.
        limit: u64,
        /// The item that does not fit, with its size.
        what: String,
    },
    /// The system refused memory the budget allowed (an address-space limit or the machine's
    /// memory below `--memory-limit`): a runtime failure, reported before the item is
    /// allocated instead of an abort.
    #[error(
        "{}: the system cannot give {} ({what}) although it is within the memory limit; lower \
         --memory-limit to what this machine or process may use, or make the scene smaller",
        path.display(),
        crate::units::Size(*bytes)
    )]
    OutOfMemory {
        /// The file the item comes from.
        path: PathBuf,
        /// The bytes asked for.
        bytes: u64,
        /// The item.
        what: String,
    },
    /// The frame's estimated worst-case time is above the threshold (`--force` renders it).
    #[error(
        "{}: the frame may take up to {} on this machine ({what}), more than the limit of {}; \
         lower the loop bounds, max_depth, size or spp, or pass --force to render it anyway",
        path.display(),
        crate::units::Seconds(*seconds),
        crate::units::Seconds(*limit)
    )]
    FrameCost {
        /// The scene file.
        path: PathBuf,
        /// The estimate in seconds.
        seconds: f64,
        /// The threshold in seconds.
        limit: f64,
        /// What the estimate is made of.
        what: String,
    },
    /// The output path cannot be used (bad extension, a directory that cannot be made or
    /// written, a device or read-only file in its place).
    #[error("{}: cannot write image: {message}", path.display())]
    Output {
        /// The output file.
        path: PathBuf,
        /// Why.
        message: String,
    },
    /// The output is one of the render's (or the merge's) inputs and would overwrite it.
    #[error("{}: the output is the input {}; choose another output file", path.display(), input.display())]
    OutputIsInput {
        /// The output path given.
        path: PathBuf,
        /// The input it is.
        input: PathBuf,
    },
    /// Writing the output failed (disk full, I/O error): a runtime failure.
    #[error("{}: writing failed: {source}", path.display())]
    Write {
        /// The output file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The render was stopped by its [`StopFlag`](crate::frame::StopFlag) before it had a
    /// complete image (neither bad input nor a failure: the command line exits with the
    /// status of the signal that set the flag).
    #[error("{}: the render was stopped before an image was complete", path.display())]
    Stopped {
        /// The scene file.
        path: PathBuf,
    },
    /// A file given to `poxel merge` is not a band that fits with the others.
    #[error("{}: cannot merge: {message}", path.display())]
    Band {
        /// The band file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
}

impl SceneError {
    /// True for a failure of the machine or of poxel itself rather than of the input (exit
    /// status 1, not 2).
    pub fn is_runtime_failure(&self) -> bool {
        matches!(
            self,
            SceneError::Write { .. }
                | SceneError::OutOfMemory { .. }
                | SceneError::Unverified { .. }
        )
    }

    /// A [`SceneError::Read`] for `path`.
    pub fn read(path: impl Into<PathBuf>, source: std::io::Error) -> SceneError {
        SceneError::Read {
            path: path.into(),
            source,
        }
    }
    /// A [`SceneError::Invalid`] for `path`.
    pub fn invalid(
        path: impl Into<PathBuf>,
        field: impl Into<String>,
        message: impl Into<String>,
    ) -> SceneError {
        SceneError::Invalid {
            path: path.into(),
            field: field.into(),
            message: message.into(),
        }
    }
}
