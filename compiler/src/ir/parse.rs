//! The IR text parser: the inverse of the printer (`Function`'s `Display`, see [`crate::ir`]).

use super::{
    Block, FieldId, Function, Inst, Opcode, ParamDecl, ParamId, ShaderId, Stmt, Storage, Value,
    VarDecl, VarId,
};
use crate::types::Type;
use smallvec::SmallVec;
use std::collections::HashMap;
use thiserror::Error;

/// A malformed IR text: the line (1-based) and what is wrong.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("line {line}: {message}")]
pub struct ParseError {
    /// The line.
    pub line: usize,
    /// What is wrong.
    pub message: String,
}

/// Parses one function in the text form.
pub fn parse(text: &str) -> Result<Function, ParseError> {
    let lines: Vec<(usize, &str)> = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with(';'))
        .collect();
    let mut p = P {
        lines,
        pos: 0,
        f: Function::default(),
        names: HashMap::new(),
    };
    p.function()?;
    Ok(p.f)
}

struct P<'t> {
    lines: Vec<(usize, &'t str)>,
    pos: usize,
    f: Function,
    names: HashMap<String, Value>,
}

fn err<T>(line: usize, m: impl Into<String>) -> Result<T, ParseError> {
    Err(ParseError {
        line,
        message: m.into(),
    })
}

impl<'t> P<'t> {
    fn next(&mut self) -> Result<(usize, &'t str), ParseError> {
        let l = self.lines.get(self.pos).copied();
        self.pos += 1;
        match l {
            Some(l) => Ok(l),
            None => err(
                self.lines.last().map_or(1, |l| l.0),
                "unexpected end of input",
            ),
        }
    }

    fn function(&mut self) -> Result<(), ParseError> {
        let (ln, l) = self.next()?;
        let Some(name) = l
            .strip_prefix("function ")
            .and_then(|r| r.strip_suffix(" {"))
        else {
            return err(ln, "expected `function NAME {`");
        };
        self.f.name = name.trim().to_string();
        // Declarations.
        while let Some(&(ln, l)) = self.lines.get(self.pos) {
            if let Some(r) = l.strip_prefix("field ") {
                let (n, t) = name_type(ln, r)?;
                if self.f.fields.iter().any(|f| f.name == n) {
                    return err(ln, format!("field `{n}` declared twice"));
                }
                self.f.field(n, t);
            } else if let Some(r) = l.strip_prefix("param ") {
                let (decl, value) = r
                    .split_once(" = ")
                    .ok_or(())
                    .or_else(|_| err(ln, "expected `param NAME: TYPE = VALUE`"))?;
                let (n, t) = name_type(ln, decl)?;
                if self.f.params.iter().any(|p| p.name == n) {
                    return err(ln, format!("param `{n}` declared twice"));
                }
                let mut c = SmallVec::<[f32; 4]>::new();
                for a in value.split(", ") {
                    c.push(parse_float(ln, a)?);
                }
                if c.len() != t.width() || !t.is_parameter() {
                    return err(
                        ln,
                        format!("a `{t}` parameter has {} components", t.width()),
                    );
                }
                self.f.params.push(ParamDecl {
                    name: n.to_string(),
                    ty: t,
                    value: c,
                });
            } else if let Some(r) = l.strip_prefix("var ") {
                let (idx, rest) = r.split_once(' ').unwrap_or((r, ""));
                if idx != format!("%{}", self.f.vars.len()) {
                    return err(ln, format!("expected variable %{}", self.f.vars.len()));
                }
                let (n, t) = name_type(ln, rest)?;
                self.f.vars.push(VarDecl {
                    name: n.to_string(),
                    ty: t,
                });
            } else if let Some(r) = l.strip_prefix("texture ") {
                let (slot, rest) = r.split_once(' ').unwrap_or((r, ""));
                if slot != format!("t{}", self.f.textures.len()) {
                    return err(ln, format!("expected texture t{}", self.f.textures.len()));
                }
                self.f.textures.push(unquote(ln, rest.trim())?);
            } else if let Some(r) = l.strip_prefix("shader ") {
                let (id, name) = r.split_once(' ').unwrap_or((r, ""));
                if id != format!("s{}", self.f.shaders.len()) || name.trim().is_empty() {
                    return err(
                        ln,
                        format!("expected `shader s{} NAME`", self.f.shaders.len()),
                    );
                }
                self.f.shaders.push(name.trim().to_string());
            } else {
                break;
            }
            self.pos += 1;
        }
        let (body, end) = self.block()?;
        if end != "}" {
            return err(
                self.lines[self.pos - 1].0,
                "expected `}` closing the function",
            );
        }
        self.f.body = body;
        if self.pos < self.lines.len() {
            return err(self.lines[self.pos].0, "text after the function");
        }
        Ok(())
    }

    /// Statements up to a line starting with `}`; returns the block and that line.
    fn block(&mut self) -> Result<(Block, &'t str), ParseError> {
        let mut b = Vec::new();
        loop {
            let (ln, l) = self.next()?;
            if l.starts_with('}') {
                return Ok((b, l));
            }
            let (l, origin) = self.origin(ln, l)?;
            if let Some(r) = l.strip_prefix("store ") {
                let (s, v) = r
                    .split_once(", ")
                    .ok_or(())
                    .or_else(|_| err(ln, "expected `store LOCATION, vN`"))?;
                let s = self.storage(ln, s)?;
                let v = self.value(ln, v)?;
                b.push(Stmt::Store(s, v, origin));
            } else if let Some(r) = l.strip_prefix("if ") {
                let c = r
                    .strip_suffix(" {")
                    .ok_or(())
                    .or_else(|_| err(ln, "expected `if vN {`"))?;
                let cond = self.value(ln, c)?;
                let (then, end) = self.block()?;
                let otherwise = match end {
                    "}" => Vec::new(),
                    "} else {" => {
                        let (o, end) = self.block()?;
                        if end != "}" {
                            return err(ln, "expected `}` after else");
                        }
                        o
                    }
                    _ => return err(ln, "expected `}` or `} else {`"),
                };
                b.push(Stmt::If {
                    cond,
                    then,
                    otherwise,
                });
            } else if let Some(r) = l.strip_prefix("loop ") {
                let m = r
                    .strip_suffix(" {")
                    .and_then(|m| m.parse::<u32>().ok())
                    .ok_or(())
                    .or_else(|_| err(ln, "expected `loop N {`"))?;
                let (header, end) = self.block()?;
                let c = end
                    .strip_prefix("} while ")
                    .and_then(|r| r.strip_suffix(" {"))
                    .ok_or(())
                    .or_else(|_| err(ln, "expected `} while vN {` after the loop header"))?;
                let cond = self.value(ln, c)?;
                let (body, end) = self.block()?;
                if end != "}" {
                    return err(ln, "expected `}` closing the loop");
                }
                b.push(Stmt::Loop {
                    max: m,
                    header,
                    cond,
                    body,
                });
            } else {
                let v = self.def(ln, l)?;
                self.f.values[v.0 as usize].shader = origin;
                b.push(Stmt::Def(v));
            }
        }
    }

    /// Splits a trailing ` @sN` provenance suffix off a def or store line.
    fn origin<'l>(&self, ln: usize, l: &'l str) -> Result<(&'l str, Option<ShaderId>), ParseError> {
        let Some((rest, tag)) = l.rsplit_once(" @s") else {
            return Ok((l, None));
        };
        match tag.parse::<usize>() {
            Ok(i) if i < self.f.shaders.len() => Ok((rest, Some(ShaderId(i as u32)))),
            _ => err(ln, format!("unknown shader instance `s{tag}`")),
        }
    }

    fn storage(&self, ln: usize, s: &str) -> Result<Storage, ParseError> {
        if let Some(n) = s.strip_prefix('%') {
            match n.parse::<usize>() {
                Ok(i) if i < self.f.vars.len() => Ok(Storage::Var(VarId(i as u32))),
                _ => err(ln, format!("unknown variable `{s}`")),
            }
        } else {
            match self.f.fields.iter().position(|f| f.name == s) {
                Some(i) => Ok(Storage::Field(FieldId(i as u32))),
                None => err(ln, format!("undeclared field `{s}`")),
            }
        }
    }

    fn value(&self, ln: usize, s: &str) -> Result<Value, ParseError> {
        match self.names.get(s.trim()) {
            Some(v) => Ok(*v),
            None => err(ln, format!("`{}` is not a defined value", s.trim())),
        }
    }

    fn def(&mut self, ln: usize, l: &str) -> Result<Value, ParseError> {
        let (lhs, rhs) = l
            .split_once(" = ")
            .ok_or(())
            .or_else(|_| err(ln, "expected `vN: TYPE = …`"))?;
        let (name, ty) = name_type(ln, lhs)?;
        if !name.starts_with('v') || self.names.contains_key(name) {
            return err(ln, format!("`{name}` must be a new value name `vN`"));
        }
        let (op, args) = rhs.split_once(' ').unwrap_or((rhs, ""));
        let args: Vec<&str> = if args.is_empty() {
            Vec::new()
        } else {
            args.split(", ").collect()
        };
        let inst = match op {
            "const" => {
                let mut c = SmallVec::new();
                for a in &args {
                    c.push(parse_float(ln, a)?);
                }
                if c.len() != ty.width() {
                    return err(
                        ln,
                        format!("a `{ty}` constant has {} components", ty.width()),
                    );
                }
                Inst::Const(c)
            }
            "load" => {
                if args.len() != 1 {
                    return err(ln, "expected `load LOCATION`");
                }
                Inst::Load(self.storage(ln, args[0])?)
            }
            "param" => {
                let p = match args[..] {
                    [name] => self.f.params.iter().position(|p| p.name == name),
                    _ => None,
                };
                match p {
                    Some(i) => Inst::Param(ParamId(i as u32)),
                    None => {
                        return err(
                            ln,
                            format!("expected `param NAME` of a declared param, found `{rhs}`"),
                        )
                    }
                }
            }
            "swizzle" => {
                if args.len() < 2 {
                    return err(ln, "expected `swizzle vN, c, …`");
                }
                let src = self.value(ln, args[0])?;
                let mut comps = SmallVec::new();
                for c in &args[1..] {
                    match c.parse::<u8>() {
                        Ok(k) if (k as usize) < self.f.ty(src).width() => comps.push(k),
                        _ => return err(ln, format!("bad component `{c}`")),
                    }
                }
                Inst::Swizzle(src, comps)
            }
            "construct" => {
                let mut parts = SmallVec::new();
                for a in &args {
                    parts.push(self.value(ln, a)?);
                }
                if parts.is_empty() {
                    return err(ln, "construct needs operands");
                }
                Inst::Construct(parts)
            }
            "tex" => {
                if args.len() != 3 {
                    return err(ln, "expected `tex tN, vUV, vWIDTH`");
                }
                let slot = args[0]
                    .strip_prefix('t')
                    .and_then(|s| s.parse::<u16>().ok())
                    .filter(|s| (*s as usize) < self.f.textures.len())
                    .ok_or(())
                    .or_else(|_| err(ln, format!("unknown texture `{}`", args[0])))?;
                Inst::Texture(slot, self.value(ln, args[1])?, self.value(ln, args[2])?)
            }
            m => match Opcode::from_mnemonic(m) {
                Some(op) => {
                    if args.len() != op.arity() {
                        return err(
                            ln,
                            format!("`{m}` takes {} operands, found {}", op.arity(), args.len()),
                        );
                    }
                    let mut a = SmallVec::new();
                    for x in &args {
                        a.push(self.value(ln, x)?);
                    }
                    Inst::Op(op, a)
                }
                None => return err(ln, format!("unknown operation `{m}`")),
            },
        };
        let v = self.f.add_value(ty, inst);
        self.names.insert(name.to_string(), v);
        Ok(v)
    }
}

fn name_type(ln: usize, s: &str) -> Result<(&str, Type), ParseError> {
    let (n, t) = s
        .split_once(':')
        .ok_or(())
        .or_else(|_| err(ln, "expected `NAME: TYPE`"))?;
    match Type::from_name(t.trim()) {
        Some(ty) if ty.width() > 0 => Ok((n.trim(), ty)),
        _ => err(ln, format!("unknown type `{}`", t.trim())),
    }
}

fn parse_float(ln: usize, s: &str) -> Result<f32, ParseError> {
    let s = s.trim();
    if let Some(h) = s.strip_prefix("0x") {
        return u32::from_str_radix(h, 16)
            .map(f32::from_bits)
            .or_else(|_| err(ln, format!("bad float bits `{s}`")));
    }
    s.parse::<f32>()
        .or_else(|_| err(ln, format!("bad number `{s}`")))
}

fn unquote(ln: usize, s: &str) -> Result<String, ParseError> {
    let Some(inner) = s.strip_prefix('"').and_then(|r| r.strip_suffix('"')) else {
        return err(ln, "expected a quoted file name");
    };
    let mut out = String::new();
    let mut chars = inner.chars();
    while let Some(c) = chars.next() {
        if c != '\\' {
            out.push(c);
            continue;
        }
        match chars.next() {
            Some('n') => out.push('\n'),
            Some('t') => out.push('\t'),
            Some('r') => out.push('\r'),
            Some('0') => out.push('\0'),
            Some('\\') => out.push('\\'),
            Some('"') => out.push('"'),
            Some('\'') => out.push('\''),
            Some('u') => {
                let hex: String = chars.by_ref().skip(1).take_while(|c| *c != '}').collect();
                match u32::from_str_radix(&hex, 16).ok().and_then(char::from_u32) {
                    Some(ch) => out.push(ch),
                    None => return err(ln, "bad \\u escape"),
                }
            }
            _ => return err(ln, "bad escape in string"),
        }
    }
    Ok(out)
}
