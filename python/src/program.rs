//! `poxel.compile()`: a material through the command line's compile pipeline
//! (`poxel compile`'s options, `compile_material`, its `--emit stats` record), and
//! `Program.shade()`: the program run on arrays of samples, packet by packet, for a program
//! that calls no host service.

use crate::errors::{compile_error, value_error, Error};
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods};
use poxel::compile_cmd;
use poxel_compiler::Session;
use poxel_optimizer::Level;
use poxel_renderer::prepare::{compile_material, CompileError, CompiledMaterial};
use poxel_vm::{FieldSlot, FieldType, Host, Packet, ParamBlock, RegType, Services, Vm};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::collections::HashMap;
use std::path::PathBuf;
use std::str::FromStr;

/// The options of `poxel.compile()`.
#[derive(FromPyObject)]
#[pyo3(from_item_all)]
pub struct CompileRequest {
    /// The source text, if not a file.
    text: Option<String>,
    /// The file, or the name the text is shown under in diagnostics.
    path: PathBuf,
    material: Option<String>,
    level: String,
    passes: Option<Vec<String>>,
    error_budget: Option<f32>,
}

/// A compiled, verified material.
#[pyclass(frozen, module = "poxel._poxel")]
pub struct Program {
    material: String,
    level: u8,
    compiled: CompiledMaterial,
    /// `poxel compile --emit stats`'s record, as JSON.
    stats: String,
    /// The compiler's warnings, rendered (empty if none).
    warnings: String,
}

/// Why a compile failed, before it is an exception.
enum Failure {
    Source(poxel_compiler::Diagnostics),
    Options(String),
    Internal(String),
}

fn compile_program(request: &CompileRequest) -> Result<Program, Failure> {
    let level =
        Level::from_str(&request.level).map_err(|e| Failure::Options(format!("level: {e}")))?;
    if request.error_budget.is_some() && level != Level::O3 {
        // As `poxel render --error-budget`: only -O3 approximates.
        return Err(Failure::Options(format!(
            "error_budget: applies only to level 3 (level {} approximates nothing; 0 to 2 are \
             exact)",
            level as u8
        )));
    }
    let budget = request
        .error_budget
        .unwrap_or(poxel_optimizer::DEFAULT_ERROR_BUDGET);
    let options = compile_cmd::optimizer_options(level, request.passes.clone(), Vec::new(), budget)
        .map_err(Failure::Options)?;
    let mut session = Session::new();
    match &request.text {
        Some(text) => session.add_source(&request.path.to_string_lossy(), text),
        None => session.add_file(&request.path),
    }
    .map_err(Failure::Source)?;
    let warnings = session.warnings();
    let warnings = if warnings.is_empty() {
        String::new()
    } else {
        warnings.render(false)
    };
    let mut targets = compile_cmd::targets(&session, request.material.as_deref());
    let material = match targets.len() {
        1 => targets.remove(0),
        0 => {
            return Err(Failure::Source(poxel_compiler::Diagnostics::message(
                format!(
                    "{} defines no material and no shader whose parameters all have defaults",
                    request.path.display()
                ),
            )))
        }
        _ => {
            return Err(Failure::Options(format!(
                "material: the source defines {} ({}); name the one to compile",
                targets.len(),
                targets.join(", ")
            )))
        }
    };
    let compiled = compile_material(&session, &material, &[], &options).map_err(|e| match e {
        CompileError::Source(d) => Failure::Source(d),
        CompileError::Unverified(e) => Failure::Internal(format!(
            "internal compiler error: the program for `{material}` does not verify: {e}"
        )),
    })?;
    let stats = compile_cmd::stats(&material, level as u8, &compiled).to_string();
    Ok(Program {
        material,
        level: level as u8,
        compiled,
        stats,
        warnings,
    })
}

/// Compiles one material of `.pxl` source (or a file) as `poxel compile` does.
#[pyfunction]
pub fn compile(py: Python<'_>, request: CompileRequest) -> PyResult<Program> {
    py.detach(|| compile_program(&request))
        .map_err(|f| match f {
            Failure::Source(d) => compile_error(py, &d),
            Failure::Options(m) => value_error(m),
            Failure::Internal(m) => Error::new_err(m),
        })
}

/// A host for programs that call no service: the VM never calls it.
struct NoServices;
impl Host for NoServices {}

/// One input of a shade: a field and its values, `components` per sample, sample after
/// sample.
struct Input<'a> {
    slot: &'a FieldSlot,
    values: &'a [f32],
}

/// One output: a field and its values, as the inputs.
struct Output {
    slot: FieldSlot,
    values: Vec<f32>,
}

/// Runs `program` on `n` samples: `inputs` set, `params` bound, every written field read back.
fn run_samples(
    program: &poxel_vm::VerifiedProgram,
    inputs: &[Input<'_>],
    params: Option<&ParamBlock>,
    n: usize,
) -> Vec<Output> {
    let p = program.program();
    let width = poxel_vm::DEFAULT_WIDTH;
    let mut packet = Packet::new(program, width).expect("the default width is a packet width");
    let mut vm = Vm::new();
    let mut outputs: Vec<Output> = (p.fields.iter())
        .filter(|f| f.written)
        .map(|f| Output {
            slot: f.clone(),
            values: Vec::with_capacity(n * f.ty.components()),
        })
        .collect();
    for start in (0..n).step_by(width) {
        let len = width.min(n - start);
        // Every field zero, the constants and the program's own parameter values.
        packet.bind(program);
        if let Some(block) = params {
            packet
                .bind_params(program, block)
                .expect("the block is the program's");
        }
        packet.set_len(len).expect("len is at most the width");
        for input in inputs {
            let k = input.slot.ty.components();
            let rows = &input.values[start * k..(start + len) * k];
            for (lane, value) in rows.chunks_exact(k).enumerate() {
                packet.set(input.slot, lane, value);
            }
        }
        vm.run(program, &mut packet, &mut NoServices);
        for out in &mut outputs {
            let k = out.slot.ty.components();
            for lane in 0..len {
                out.values
                    .extend_from_slice(&packet.get(&out.slot, lane)[..k]);
            }
        }
    }
    outputs
}

/// `ty`'s name, as the source spells it.
fn type_name(ty: FieldType) -> &'static str {
    ty.name()
}

#[pymethods]
impl Program {
    /// The material (or shader) compiled.
    #[getter]
    fn material(&self) -> &str {
        &self.material
    }

    /// The optimization level it was compiled at.
    #[getter]
    fn level(&self) -> u8 {
        self.level
    }

    /// `poxel compile --emit stats`'s record: instructions, registers, passes, ...
    #[getter]
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        crate::convert::json_loads(py, &self.stats)
    }

    /// The compiler's warnings, rendered (empty if there are none).
    #[getter]
    fn warnings(&self) -> &str {
        &self.warnings
    }

    /// The optimized IR (`poxel compile --emit ir`).
    fn ir(&self) -> String {
        self.compiled.function.to_string()
    }

    /// The verified bytecode in the VM's text format (`poxel compile --emit bytecode`).
    fn bytecode(&self) -> String {
        self.compiled.program.program().to_string()
    }

    /// The host services the program calls (`shade` runs only programs that call none).
    #[getter]
    fn services(&self) -> Vec<&'static str> {
        self.compiled.program.program().services().names()
    }

    /// The fields: name → `{"type", "components", "read", "written"}`, in register order.
    #[getter]
    fn fields<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let out = PyDict::new(py);
        for f in &self.compiled.program.program().fields {
            let d = PyDict::new(py);
            d.set_item("type", type_name(f.ty))?;
            d.set_item("components", f.ty.components())?;
            d.set_item("read", f.read)?;
            d.set_item("written", f.written)?;
            out.set_item(&f.name, d)?;
        }
        Ok(out)
    }

    /// The run-time parameters: name → `{"type", "components", "value"}` (the value compiled
    /// in). A program specialized on its values (level 2 and 3) has none.
    #[getter]
    fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let out = PyDict::new(py);
        for p in &self.compiled.program.program().params {
            let d = PyDict::new(py);
            d.set_item("type", type_name(p.ty))?;
            d.set_item("components", p.ty.components())?;
            d.set_item("value", p.value.clone())?;
            out.set_item(&p.name, d)?;
        }
        Ok(out)
    }

    /// Runs the program on `n` samples. `inputs`: field → float32 array of shape
    /// (n, components), C-contiguous; `params`: run-time parameter → its components. Returns
    /// every written field as a flat array (n × components values; booleans as bool).
    #[pyo3(signature = (inputs, params, n))]
    fn shade<'py>(
        &self,
        py: Python<'py>,
        inputs: HashMap<String, PyReadonlyArray2<'py, f32>>,
        params: HashMap<String, Vec<f32>>,
        n: usize,
    ) -> PyResult<Bound<'py, PyDict>> {
        let program = &self.compiled.program;
        let p = program.program();
        let services = p.services();
        if services != Services::NONE {
            return Err(value_error(format!(
                "`{}` calls host services ({}): shade() runs only programs that call none \
                 (render a scene for the others)",
                self.material,
                services.names().join(", ")
            )));
        }
        let field_names = || {
            p.fields
                .iter()
                .map(|f| f.name.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        };
        let mut given = Vec::new();
        for (name, array) in &inputs {
            let slot = p.field(name).ok_or_else(|| {
                value_error(format!(
                    "`{}` has no field `{name}` (its fields: {})",
                    self.material,
                    field_names()
                ))
            })?;
            let k = slot.ty.components();
            if array.shape() != [n, k] {
                return Err(value_error(format!(
                    "field `{name}` is a {} ({k} component{}): {n} samples need shape ({n}, {k}), \
                     not {:?}",
                    type_name(slot.ty),
                    if k == 1 { "" } else { "s" },
                    array.shape()
                )));
            }
            let values = array.as_slice()?;
            given.push(Input { slot, values });
        }
        let missing: Vec<&str> = (p.fields.iter())
            .filter(|f| f.read && !inputs.contains_key(&f.name))
            .map(|f| f.name.as_str())
            .collect();
        if !missing.is_empty() {
            return Err(value_error(format!(
                "`{}` reads field{} {}: give {}",
                self.material,
                if missing.len() == 1 { "" } else { "s" },
                missing.join(", "),
                if missing.len() == 1 { "it" } else { "them" }
            )));
        }
        let block = if params.is_empty() {
            None
        } else {
            let mut block = ParamBlock::of(p);
            for (name, value) in &params {
                if p.param(name).is_none() {
                    let known: Vec<&str> = p.params.iter().map(|s| s.name.as_str()).collect();
                    return Err(value_error(format!(
                        "`{}` has no run-time parameter `{name}` (its parameters: {}; a \
                         program compiled at level 2 or 3 is specialized on its values and has \
                         none: compile at level 0 or 1 to set them)",
                        self.material,
                        if known.is_empty() {
                            "none".to_string()
                        } else {
                            known.join(", ")
                        }
                    )));
                }
                block
                    .set(p, name, value)
                    .map_err(|e| value_error(format!("parameter `{name}`: {e}")))?;
            }
            Some(block)
        };
        let outputs = py.detach(|| run_samples(program, &given, block.as_ref(), n));
        let out = PyDict::new(py);
        for o in outputs {
            let k = o.slot.ty.components();
            let array = if o.slot.ty.reg_type() == RegType::Mask {
                let flags: Vec<bool> = o.values.iter().map(|&v| v != 0.0).collect();
                PyArray1::from_vec(py, flags).into_any()
            } else if k == 1 {
                PyArray1::from_vec(py, o.values).into_any()
            } else {
                PyArray1::from_vec(py, o.values).reshape([n, k])?.into_any()
            };
            out.set_item(&o.slot.name, array)?;
        }
        Ok(out)
    }

    fn __repr__(&self) -> String {
        let p = self.compiled.program.program();
        format!(
            "<poxel.Program `{}` -O{}: {} instructions, {} fields, {} parameters>",
            self.material,
            self.level,
            p.code.len(),
            p.fields.len(),
            p.params.len()
        )
    }
}
