//! The package's exceptions: `poxel.Error` and its kinds, raised with what is known of where
//! the error is (file, line, column).

use poxel_renderer::SceneError as RenderError;
use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyValueError};
use pyo3::prelude::*;

create_exception!(
    poxel,
    Error,
    PyException,
    "The base of poxel's errors (bad options are ValueError, as in Python)."
);
create_exception!(
    poxel,
    CompileError,
    Error,
    "Shader source that does not compile: `file`, `line`, `column` of the first error (None \
     where there is none, e.g. an unknown material) and `diagnostic`, the compiler's rendered \
     diagnostics."
);
create_exception!(
    poxel,
    SceneError,
    Error,
    "A scene that cannot be loaded, compiled or rendered: `path` (the scene or the file it \
     concerns), `line` and `column` (for a syntax error), `field` (for a value out of range), \
     `material` (for a material that does not compile)."
);
create_exception!(
    poxel,
    BenchError,
    Error,
    "A benchmark that cannot be run (its scene, its reference image, its options)."
);

/// Adds the exceptions to the module.
pub fn add(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("Error", py.get_type::<Error>())?;
    m.add("CompileError", py.get_type::<CompileError>())?;
    m.add("SceneError", py.get_type::<SceneError>())?;
    m.add("BenchError", py.get_type::<BenchError>())?;
    Ok(())
}

/// A `ValueError`: an option out of range or of the wrong kind.
pub fn value_error(message: impl Into<String>) -> PyErr {
    PyValueError::new_err(message.into())
}

/// A `BenchError` (the benchmark's errors are messages naming what is wrong).
pub fn bench_error(message: String) -> PyErr {
    BenchError::new_err(message)
}

/// Sets the attributes of exception `err`.
fn with_attributes(py: Python<'_>, err: PyErr, attrs: &[(&str, Py<PyAny>)]) -> PyErr {
    let value = err.value(py);
    for (name, v) in attrs {
        // Setting an attribute of a fresh exception does not fail.
        let _ = value.setattr(*name, v.bind(py));
    }
    err
}

/// The exception of a render's error: a `ValueError` for an option the command line would
/// refuse (`--spp`, `--error-budget`, `--specialize`, named as the Python arguments), else a
/// `SceneError` with what is known of where.
pub fn scene_error(py: Python<'_>, e: &RenderError) -> PyErr {
    if let RenderError::Invalid { field, message, .. } = e {
        if let Some(flag) = field.strip_prefix("--") {
            return value_error(format!("{}: {message}", flag.replace('-', "_")));
        }
    }
    let none = || py.None();
    let text = |s: &str| s.into_pyobject(py).expect("a str").into_any().unbind();
    let path = |p: &std::path::Path| text(&p.display().to_string());
    let (mut p, mut line, mut column, mut field, mut material) =
        (none(), none(), none(), none(), none());
    match e {
        RenderError::Syntax {
            path: at,
            line: l,
            column: c,
            ..
        } => {
            p = path(at);
            line = l.into_pyobject(py).expect("an int").into_any().unbind();
            column = c.into_pyobject(py).expect("an int").into_any().unbind();
        }
        RenderError::Invalid {
            path: at, field: f, ..
        } => {
            p = path(at);
            field = text(f);
        }
        RenderError::Material { material: m, .. } | RenderError::Unverified { material: m, .. } => {
            material = text(m);
        }
        RenderError::Read { path: at, .. }
        | RenderError::Mesh { path: at, .. }
        | RenderError::Texture { path: at, .. }
        | RenderError::MemoryLimit { path: at, .. }
        | RenderError::OutOfMemory { path: at, .. }
        | RenderError::FrameCost { path: at, .. } => p = path(at),
        _ => {}
    }
    with_attributes(
        py,
        SceneError::new_err(e.to_string()),
        &[
            ("path", p),
            ("line", line),
            ("column", column),
            ("field", field),
            ("material", material),
        ],
    )
}

/// A `CompileError` of the compiler's diagnostics.
pub fn compile_error(py: Python<'_>, d: &poxel_compiler::Diagnostics) -> PyErr {
    let rendered = d.render(false);
    let location = d.location();
    let int = |n: usize| n.into_pyobject(py).expect("an int").into_any().unbind();
    let (file, line, column) = match &location {
        Some(at) => (
            at.file
                .as_str()
                .into_pyobject(py)
                .expect("a str")
                .into_any()
                .unbind(),
            int(at.line),
            int(at.column),
        ),
        None => (py.None(), py.None(), py.None()),
    };
    let first = d
        .items
        .iter()
        .find(|i| i.severity == poxel_compiler::diag::Severity::Error)
        .map_or_else(|| rendered.trim().to_string(), |i| i.message.clone());
    let message = match &location {
        Some(at) => format!("{}:{}:{}: {first}", at.file, at.line, at.column),
        None => first,
    };
    with_attributes(
        py,
        CompileError::new_err(message),
        &[
            ("file", file),
            ("line", line),
            ("column", column),
            (
                "diagnostic",
                rendered
                    .into_pyobject(py)
                    .expect("a str")
                    .into_any()
                    .unbind(),
            ),
        ],
    )
}
