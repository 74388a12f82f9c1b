//! Data specialization for re-shading (Guenter, Knoblock & Ruf): split a program into the
//! part that does not depend on one input (run once, its results cached per sample) and the
//! part that does (run per frame, reading the cache).

use crate::walk::{for_each_stmt, operands};
use crate::{optimize, Facts, Level, Options};
use poxel_compiler::ir::{Block, FieldId, Function, Inst, Stmt, Storage};
use poxel_compiler::{Session, Value as ParamValue};
use std::collections::HashSet;
use thiserror::Error;

/// Why a split failed.
#[derive(Debug, Error)]
pub enum SplitError {
    /// The function has no field of that name.
    #[error("`{0}` is not a field of the program")]
    NoField(String),
    /// The material could not be lowered.
    #[error("lowering failed:\n{0}")]
    Lower(String),
    /// Fewer than two distinct values were given.
    #[error("varying `{0}` needs at least two distinct values")]
    TooFewValues(String),
    /// The parameter is no run-time parameter of the program (a file name, a shader, or a
    /// value computed from fields), so it cannot become a per-sample input.
    #[error(
        "parameter `{0}` is not a run-time parameter of the program (a number, colour, vector or bool given to a top-level shader)"
    )]
    Structural(String),
}

/// The two halves of a split program.
#[derive(Clone, Debug)]
pub struct Split {
    /// Run once per sample: computes everything independent of the varying input and writes
    /// it to the `cache_fields`. Its other field writes are scratch.
    pub invariant: Function,
    /// Run per frame: reads the varying field, the cache fields and the ordinary inputs, and
    /// writes the outputs of the original program.
    pub variant: Function,
    /// The fields the invariant part writes and the variant part reads (`$cache0`, …).
    pub cache_fields: Vec<String>,
    /// The field holding the varying value in the variant part.
    pub varying_field: String,
}

/// Splits `f` on the field `varying`. Values that do not depend on it (data or control)
/// and are defined outside loops and outside `if`s on dependent conditions are computed by
/// the invariant part; those the variant part needs are passed through cache fields. Both
/// halves are optimized with `options` (the invariant one with the cache fields as its only
/// outputs). `f` is optimized with `options` first: use `-O2` with a known light count, so
/// the light loop unrolls and its light samples and shadow rays land in the invariant part.
pub fn split_on_field(f: &Function, varying: &str, options: &Options) -> Result<Split, SplitError> {
    // Step 0: optimize first, so constants fold and loops with a known trip count unroll
    // (a value inside a loop cannot be cached: it changes per iteration).
    let (f, _) = optimize(f.clone(), options);
    let f = &f;
    let vf = f
        .fields
        .iter()
        .position(|d| d.name == varying)
        .map(|i| Storage::Field(FieldId(i as u32)))
        .ok_or_else(|| SplitError::NoField(varying.to_string()))?;
    // Step 1: taint — values and storages that depend on the varying field.
    let mut tainted = vec![false; f.values.len()];
    let mut storages: HashSet<Storage> = HashSet::from([vf]);
    loop {
        let before = (tainted.iter().filter(|t| **t).count(), storages.len());
        taint_block(f, &f.body, false, &mut tainted, &mut storages);
        if before == (tainted.iter().filter(|t| **t).count(), storages.len()) {
            break;
        }
    }
    // Step 2: which values are cacheable (untainted, outside loops and dependent ifs), and
    // which of them the variant part uses.
    let mut cacheable = vec![false; f.values.len()];
    mark_cacheable(&f.body, &tainted, &mut cacheable);
    let mut needed = vec![false; f.values.len()];
    for_each_stmt(&f.body, &mut |s| match s {
        Stmt::Def(v) if !cacheable[v.0 as usize] => {
            for a in operands(&f.value(*v).inst) {
                needed[a.0 as usize] = true;
            }
        }
        Stmt::Store(_, v, _) | Stmt::If { cond: v, .. } | Stmt::Loop { cond: v, .. } => {
            needed[v.0 as usize] = true
        }
        _ => {}
    });
    // Step 3: the variant part: cached values become loads of cache fields.
    let mut variant = f.clone();
    let mut invariant = f.clone();
    let mut cache_fields = Vec::new();
    let mut cache_of: Vec<Option<FieldId>> = vec![None; f.values.len()];
    for v in crate::walk::defined_values(&f.body) {
        let i = v.0 as usize;
        if cacheable[i] && needed[i] && !matches!(f.value(v).inst, Inst::Const(_)) {
            let name = format!("$cache{}", cache_fields.len());
            let ty = f.ty(v);
            let id = variant.field(&name, ty);
            invariant.field(&name, ty);
            variant.values[i].inst = Inst::Load(Storage::Field(id));
            cache_of[i] = Some(id);
            cache_fields.push(name);
        }
    }
    // Step 4: the invariant part: no dependent code, plus stores of the cached values.
    let body = std::mem::take(&mut invariant.body);
    invariant.body = invariant_block(body, &tainted, &storages, &cache_of);
    let cache_opts = Options {
        facts: Facts {
            outputs: Some(cache_fields.clone()),
            ..options.facts.clone()
        },
        level: options.level.max(Level::O1),
        ..options.clone()
    };
    let (invariant, _) = optimize(invariant, &cache_opts);
    let (variant, _) = optimize(variant, options);
    Ok(Split {
        invariant,
        variant,
        cache_fields,
        varying_field: varying.to_string(),
    })
}

fn taint_block(
    f: &Function,
    b: &Block,
    control: bool,
    tainted: &mut [bool],
    storages: &mut HashSet<Storage>,
) {
    for s in b {
        match s {
            Stmt::Def(v) => {
                let t = match &f.value(*v).inst {
                    Inst::Load(st) => storages.contains(st),
                    inst => operands(inst).iter().any(|a| tainted[a.0 as usize]),
                };
                tainted[v.0 as usize] |= t;
            }
            Stmt::Store(st, v, _) => {
                if control || tainted[v.0 as usize] {
                    storages.insert(*st);
                }
            }
            Stmt::If {
                cond,
                then,
                otherwise,
            } => {
                let c = control || tainted[cond.0 as usize];
                taint_block(f, then, c, tainted, storages);
                taint_block(f, otherwise, c, tainted, storages);
            }
            Stmt::Loop {
                header, cond, body, ..
            } => {
                // The loop's trip count may depend on the varying value: run the analysis
                // twice (the condition is known only after the header).
                for _ in 0..2 {
                    let c = control || tainted[cond.0 as usize];
                    taint_block(f, header, c, tainted, storages);
                    taint_block(f, body, c, tainted, storages);
                }
            }
        }
    }
}

fn mark_cacheable(b: &Block, tainted: &[bool], cacheable: &mut [bool]) {
    for s in b {
        match s {
            Stmt::Def(v) => cacheable[v.0 as usize] = !tainted[v.0 as usize],
            Stmt::If {
                cond,
                then,
                otherwise,
            } if !tainted[cond.0 as usize] => {
                mark_cacheable(then, tainted, cacheable);
                mark_cacheable(otherwise, tainted, cacheable);
            }
            _ => {}
        }
    }
}

fn invariant_block(
    b: Block,
    tainted: &[bool],
    storages: &HashSet<Storage>,
    cache_of: &[Option<FieldId>],
) -> Block {
    let mut out = Vec::new();
    for s in b {
        match s {
            Stmt::Def(v) => {
                if tainted[v.0 as usize] {
                    continue;
                }
                out.push(Stmt::Def(v));
                if let Some(id) = cache_of[v.0 as usize] {
                    // Glue of the split, no shader's work.
                    out.push(Stmt::Store(Storage::Field(id), v, None));
                }
            }
            Stmt::Store(st, v, o) => {
                if !tainted[v.0 as usize] && !storages.contains(&st) {
                    out.push(Stmt::Store(st, v, o));
                }
            }
            Stmt::If {
                cond,
                then,
                otherwise,
            } => {
                if !tainted[cond.0 as usize] {
                    out.push(Stmt::If {
                        cond,
                        then: invariant_block(then, tainted, storages, cache_of),
                        otherwise: invariant_block(otherwise, tainted, storages, cache_of),
                    });
                }
            }
            Stmt::Loop {
                max,
                header,
                cond,
                body,
            } => {
                // A loop is kept whole if nothing in it depends on the varying value.
                let mut dependent = tainted[cond.0 as usize];
                for_each_stmt(&header, &mut |s| dependent |= stmt_tainted(s, tainted));
                for_each_stmt(&body, &mut |s| dependent |= stmt_tainted(s, tainted));
                if !dependent {
                    out.push(Stmt::Loop {
                        max,
                        header,
                        cond,
                        body,
                    });
                }
            }
        }
    }
    out
}

fn stmt_tainted(s: &Stmt, tainted: &[bool]) -> bool {
    match s {
        Stmt::Def(v) | Stmt::Store(_, v, _) => tainted[v.0 as usize],
        Stmt::If { cond, .. } | Stmt::Loop { cond, .. } => tainted[cond.0 as usize],
    }
}

/// Makes the material parameter `param` a per-sample input: the material is lowered to its
/// generic program (every top-level numeric parameter a run-time parameter, `param` bound to
/// the first of `values`, which checks its type), and the reads of `param` become loads of a
/// new field `$param.NAME`, which the re-shader sets per frame; `split_on_field`'s optimizer
/// run binds the other parameters (`specialize_params`). Fails if `param` is no run-time
/// parameter: a string (a file), a shader, or a value computed from fields.
pub fn parameterize(
    session: &Session,
    material: &str,
    overrides: &[(String, ParamValue)],
    param: &str,
    values: &[ParamValue],
) -> Result<Function, SplitError> {
    let first = match (values.first(), values.iter().any(|v| *v != values[0])) {
        (Some(a), true) => a.clone(),
        _ => return Err(SplitError::TooFewValues(param.to_string())),
    };
    let mut o: Vec<(String, ParamValue)> = overrides
        .iter()
        .filter(|(n, _)| n != param)
        .cloned()
        .collect();
    o.push((param.to_string(), first));
    let mut f = session
        .lower(material, &o)
        .map_err(|d| SplitError::Lower(d.to_string()))?;
    // Every top-level call with the parameter has a slot of its own; an override sets them all.
    let slots: Vec<usize> = (f.params_named(param).iter())
        .map(|p| p.0 as usize)
        .collect();
    let Some(&slot) = slots.first() else {
        return Err(SplitError::Structural(param.to_string()));
    };
    let ty = f.params[slot].ty;
    if slots.iter().any(|&i| f.params[i].ty != ty) {
        return Err(SplitError::Structural(param.to_string()));
    }
    let id = f.field(&format!("$param.{param}"), ty);
    for d in &mut f.values {
        if let Inst::Param(p) = d.inst {
            if slots.contains(&(p.0 as usize)) {
                d.inst = Inst::Load(Storage::Field(id));
            }
        }
    }
    Ok(f)
}

/// [`parameterize`] then [`split_on_field`]: the API the renderer's `--vary MATERIAL.PARAM`
/// calls. The variant part reads the parameter from the field [`Split::varying_field`].
pub fn split_on_param(
    session: &Session,
    material: &str,
    overrides: &[(String, ParamValue)],
    param: &str,
    values: &[ParamValue],
    options: &Options,
) -> Result<Split, SplitError> {
    let f = parameterize(session, material, overrides, param, values)?;
    split_on_field(&f, &format!("$param.{param}"), options)
}
