//! The IR verifier: the optimizer's driver runs it between passes (debug builds, or on
//! request), tests run it on what lowering produces.

use super::walk::operands;
use super::{Block, Function, Inst, ShaderId, Stmt, Storage, Value};
use crate::types::Type;
use thiserror::Error;

/// A broken IR invariant, found after the pass named in the driver's message.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum VerifyError {
    /// A value is defined twice.
    #[error("v{0} is defined twice")]
    Redefined(u32),
    /// A value is used where no definition reaches (not yet defined, or defined in a block
    /// that does not enclose the use).
    #[error("v{value} is used in `{at}` but not defined in scope")]
    NotInScope {
        /// The value.
        value: u32,
        /// What uses it.
        at: String,
    },
    /// A handle points outside its arena.
    #[error("{0} is out of range")]
    OutOfRange(String),
    /// A store's value does not fit its storage.
    #[error("store to {storage}: a {found} value does not fit a {expected}")]
    StoreType {
        /// The storage name.
        storage: String,
        /// Its type.
        expected: Type,
        /// The value's type.
        found: Type,
    },
    /// A parameter read has another type than the parameter.
    #[error("param {param}: a {found} value reads a {expected} parameter")]
    ParamType {
        /// The parameter's name.
        param: String,
        /// Its type.
        expected: Type,
        /// The value's type.
        found: Type,
    },
    /// A condition is not a boolean.
    #[error("condition v{0} is not a bool")]
    Condition(u32),
}

/// Checks that every value is defined once, every use is dominated by its definition in an
/// enclosing block, handles (provenance included) are in range, stores fit their storage and conditions are `bool`.
pub fn verify(f: &Function) -> Result<(), VerifyError> {
    let mut defined = vec![false; f.values.len()];
    let mut in_scope = vec![false; f.values.len()];
    check_block(f, &f.body, &mut defined, &mut in_scope)
}

fn check_use(
    f: &Function,
    v: Value,
    in_scope: &[bool],
    at: &dyn Fn() -> String,
) -> Result<(), VerifyError> {
    if v.0 as usize >= f.values.len() {
        return Err(VerifyError::OutOfRange(format!("v{}", v.0)));
    }
    if !in_scope[v.0 as usize] {
        return Err(VerifyError::NotInScope {
            value: v.0,
            at: at(),
        });
    }
    Ok(())
}

/// A provenance must name one of the function's shader instances.
fn check_origin(f: &Function, origin: Option<ShaderId>) -> Result<(), VerifyError> {
    match origin {
        Some(s) if s.0 as usize >= f.shaders.len() => {
            Err(VerifyError::OutOfRange(format!("shader instance s{}", s.0)))
        }
        _ => Ok(()),
    }
}

fn check_storage(f: &Function, s: Storage) -> Result<(), VerifyError> {
    let ok = match s {
        Storage::Field(x) => (x.0 as usize) < f.fields.len(),
        Storage::Var(x) => (x.0 as usize) < f.vars.len(),
    };
    if ok {
        Ok(())
    } else {
        Err(VerifyError::OutOfRange(format!("{s:?}")))
    }
}

fn check_block(
    f: &Function,
    b: &Block,
    defined: &mut [bool],
    in_scope: &mut [bool],
) -> Result<(), VerifyError> {
    let mut here = Vec::new();
    let result = (|| {
        for s in b {
            match s {
                Stmt::Def(v) => {
                    let i = v.0 as usize;
                    if i >= f.values.len() {
                        return Err(VerifyError::OutOfRange(format!("v{i}")));
                    }
                    if defined[i] {
                        return Err(VerifyError::Redefined(v.0));
                    }
                    let inst = &f.value(*v).inst;
                    for a in operands(inst) {
                        check_use(f, a, in_scope, &|| format!("v{}", v.0))?;
                    }
                    if let Inst::Load(st) = inst {
                        check_storage(f, *st)?;
                    }
                    if let Inst::Param(p) = inst {
                        match f.params.get(p.0 as usize) {
                            None => return Err(VerifyError::OutOfRange(format!("param {}", p.0))),
                            Some(d) if d.ty != f.ty(*v) => {
                                return Err(VerifyError::ParamType {
                                    param: d.name.clone(),
                                    expected: d.ty,
                                    found: f.ty(*v),
                                })
                            }
                            Some(_) => {}
                        }
                    }
                    if let Inst::Texture(t, ..) = inst {
                        if *t as usize >= f.textures.len() {
                            return Err(VerifyError::OutOfRange(format!("texture t{t}")));
                        }
                    }
                    check_origin(f, f.value(*v).shader)?;
                    defined[i] = true;
                    in_scope[i] = true;
                    here.push(i);
                }
                Stmt::Store(st, v, origin) => {
                    check_storage(f, *st)?;
                    check_origin(f, *origin)?;
                    check_use(f, *v, in_scope, &|| {
                        format!("store {}", f.storage_name(*st))
                    })?;
                    let (expected, found) = (f.storage_ty(*st), f.ty(*v));
                    if expected.width() != found.width() {
                        return Err(VerifyError::StoreType {
                            storage: f.storage_name(*st),
                            expected,
                            found,
                        });
                    }
                }
                Stmt::If {
                    cond,
                    then,
                    otherwise,
                } => {
                    check_use(f, *cond, in_scope, &|| "if".to_string())?;
                    if f.ty(*cond) != Type::Bool {
                        return Err(VerifyError::Condition(cond.0));
                    }
                    check_block(f, then, defined, in_scope)?;
                    check_block(f, otherwise, defined, in_scope)?;
                }
                Stmt::Loop {
                    header, cond, body, ..
                } => {
                    // The condition may be defined in the header: check it inside the
                    // header's scope by verifying header and body as one scope.
                    let mut inner = header.clone();
                    inner.push(Stmt::If {
                        cond: *cond,
                        then: body.clone(),
                        otherwise: Vec::new(),
                    });
                    check_block(f, &inner, defined, in_scope)?;
                }
            }
        }
        Ok(())
    })();
    for i in here {
        in_scope[i] = false;
    }
    result
}
