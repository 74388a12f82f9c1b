//! The IR text printer: `Function`'s `Display`, the inverse of [`parse`](super::parse).

use super::{Block, Function, Inst, ShaderId, Stmt};
use std::fmt;

/// Writes a float so that parsing it back gives the same bits.
pub(crate) fn write_float(f: &mut fmt::Formatter<'_>, x: f32) -> fmt::Result {
    if x.is_nan() {
        write!(f, "0x{:08x}", x.to_bits())
    } else {
        write!(f, "{x:?}")
    }
}

/// The ` @sN` provenance suffix of a def or store.
fn write_origin(f: &mut fmt::Formatter<'_>, origin: Option<ShaderId>) -> fmt::Result {
    match origin {
        Some(s) => write!(f, " @s{}", s.0),
        None => Ok(()),
    }
}

impl fmt::Display for Function {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "function {} {{", self.name)?;
        for fd in &self.fields {
            writeln!(f, "  field {}: {}", fd.name, fd.ty)?;
        }
        for p in &self.params {
            write!(f, "  param {}: {} =", p.name, p.ty)?;
            for (i, x) in p.value.iter().enumerate() {
                f.write_str(if i == 0 { " " } else { ", " })?;
                write_float(f, *x)?;
            }
            writeln!(f)?;
        }
        for (i, v) in self.vars.iter().enumerate() {
            writeln!(f, "  var %{i} {}: {}", v.name, v.ty)?;
        }
        for (i, t) in self.textures.iter().enumerate() {
            writeln!(f, "  texture t{i} {t:?}")?;
        }
        for (i, s) in self.shaders.iter().enumerate() {
            writeln!(f, "  shader s{i} {s}")?;
        }
        self.write_block(f, &self.body, 1)?;
        writeln!(f, "}}")
    }
}

impl Function {
    fn write_block(&self, f: &mut fmt::Formatter<'_>, b: &Block, depth: usize) -> fmt::Result {
        let pad = "  ".repeat(depth);
        for s in b {
            match s {
                Stmt::Def(v) => {
                    let d = self.value(*v);
                    write!(f, "{pad}v{}: {} = ", v.0, d.ty)?;
                    match &d.inst {
                        Inst::Const(c) => {
                            f.write_str("const")?;
                            for (i, x) in c.iter().enumerate() {
                                f.write_str(if i == 0 { " " } else { ", " })?;
                                write_float(f, *x)?;
                            }
                        }
                        Inst::Load(s) => write!(f, "load {}", self.storage_name(*s))?,
                        Inst::Param(p) => write!(f, "param {}", self.params[p.0 as usize].name)?,
                        Inst::Op(op, args) => {
                            f.write_str(op.mnemonic())?;
                            for (i, a) in args.iter().enumerate() {
                                write!(f, "{}v{}", if i == 0 { " " } else { ", " }, a.0)?;
                            }
                        }
                        Inst::Swizzle(a, comps) => {
                            write!(f, "swizzle v{}", a.0)?;
                            for c in comps {
                                write!(f, ", {c}")?;
                            }
                        }
                        Inst::Construct(args) => {
                            f.write_str("construct")?;
                            for (i, a) in args.iter().enumerate() {
                                write!(f, "{}v{}", if i == 0 { " " } else { ", " }, a.0)?;
                            }
                        }
                        Inst::Texture(t, uv, w) => write!(f, "tex t{t}, v{}, v{}", uv.0, w.0)?,
                    }
                    write_origin(f, d.shader)?;
                    writeln!(f)?;
                }
                Stmt::Store(s, v, origin) => {
                    write!(f, "{pad}store {}, v{}", self.storage_name(*s), v.0)?;
                    write_origin(f, *origin)?;
                    writeln!(f)?;
                }
                Stmt::If {
                    cond,
                    then,
                    otherwise,
                } => {
                    writeln!(f, "{pad}if v{} {{", cond.0)?;
                    self.write_block(f, then, depth + 1)?;
                    if otherwise.is_empty() {
                        writeln!(f, "{pad}}}")?;
                    } else {
                        writeln!(f, "{pad}}} else {{")?;
                        self.write_block(f, otherwise, depth + 1)?;
                        writeln!(f, "{pad}}}")?;
                    }
                }
                Stmt::Loop {
                    max,
                    header,
                    cond,
                    body,
                } => {
                    writeln!(f, "{pad}loop {max} {{")?;
                    self.write_block(f, header, depth + 1)?;
                    writeln!(f, "{pad}}} while v{} {{", cond.0)?;
                    self.write_block(f, body, depth + 1)?;
                    writeln!(f, "{pad}}}")?;
                }
            }
        }
        Ok(())
    }
}
