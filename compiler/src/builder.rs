//! Building shader graphs in Rust, without writing source text.
//!
//! The builder makes the same syntax tree the parser makes, so a graph lowers to the same IR
//! as the equivalent `.pxl` source (a test checks it). [`Session::add_graph`] prints the graph
//! as source (so diagnostics have lines to point at) and checks it like a file.
//!
//! ```
//! use poxel_compiler::builder::{call, field, float, Graph, ShaderBuilder};
//! use poxel_compiler::{Session, Type};
//! let mut g = Graph::new();
//! g.shader(
//!     ShaderBuilder::new("tint")
//!         .param("k", Type::Color, Some(call("color", [float(1.0)])))
//!         .mul_assign("C", field("k")),
//! );
//! g.material("m", call("shadowed", [call("lambert", [])]).then(call("tint", [])));
//! let mut s = Session::new();
//! s.add_graph("graph", &g).unwrap();
//! assert!(s.lower("m", &[]).is_ok());
//! ```
//!
//! [`Session::add_graph`]: crate::Session::add_graph

use crate::ast::{
    self, AssignOp, BinOp, ExprKind, Ident, Item, Param, ShaderBody, ShaderDecl, Stmt, TypeName,
};
use crate::diag::Span;
use crate::types::Type;
use std::fmt::{self, Write};
use std::ops;

/// An expression under construction (a value or a shader).
#[derive(Clone, Debug, PartialEq)]
pub struct E(pub ast::Expr);

fn mk(kind: ExprKind) -> E {
    E(ast::Expr {
        kind,
        span: Span::default(),
    })
}

fn ident(name: &str) -> Ident {
    Ident {
        name: name.to_string(),
        span: Span::default(),
    }
}

/// A float literal.
pub fn float(x: f64) -> E {
    mk(ExprKind::Float(x))
}
/// An integer literal.
pub fn int(n: i64) -> E {
    mk(ExprKind::Int(n))
}
/// A boolean literal.
pub fn boolean(b: bool) -> E {
    mk(ExprKind::Bool(b))
}
/// A string literal (a file name).
pub fn string(s: &str) -> E {
    mk(ExprKind::Str(s.to_string()))
}
/// A name: a field, parameter, local, or a shader without arguments.
pub fn field(name: &str) -> E {
    mk(ExprKind::Name(name.to_string()))
}
/// A call of a shader, built-in or constructor with positional arguments.
pub fn call<const N: usize>(callee: &str, args: [E; N]) -> E {
    call_args(callee, args.into_iter().map(Arg::from).collect())
}
/// A call with positional and named arguments.
pub fn call_args(callee: &str, args: Vec<Arg>) -> E {
    mk(ExprKind::Call {
        callee: ident(callee),
        args: args
            .into_iter()
            .map(|a| ast::Arg {
                name: a.name.as_deref().map(ident),
                value: a.value.0,
            })
            .collect(),
    })
}
/// `if cond then a else b` (shaders or values).
pub fn if_then(cond: E, then: E, otherwise: Option<E>) -> E {
    mk(ExprKind::If(
        Box::new(cond.0),
        Box::new(then.0),
        otherwise.map(|o| Box::new(o.0)),
    ))
}
/// `while cond max bound do body`.
pub fn while_max(cond: E, bound: i64, body: E) -> E {
    mk(ExprKind::While {
        cond: Box::new(cond.0),
        max: Some((bound, Span::default())),
        body: Box::new(body.0),
    })
}
/// `each_light(body)`.
pub fn each_light(body: E) -> E {
    mk(ExprKind::EachLight(Box::new(body.0)))
}
/// `sample_lights(count, body)`.
pub fn sample_lights(count: i64, body: E) -> E {
    mk(ExprKind::SampleLights {
        count: (count, Span::default()),
        body: Box::new(body.0),
    })
}

/// An argument: positional, or named with [`Arg::named`].
#[derive(Clone, Debug, PartialEq)]
pub struct Arg {
    /// The parameter name for a named argument.
    pub name: Option<String>,
    /// The value.
    pub value: E,
}

impl Arg {
    /// `name: value`.
    pub fn named(name: &str, value: E) -> Arg {
        Arg {
            name: Some(name.to_string()),
            value,
        }
    }
}

impl From<E> for Arg {
    fn from(value: E) -> Arg {
        Arg { name: None, value }
    }
}

impl E {
    fn bin(self, op: BinOp, rhs: E) -> E {
        mk(ExprKind::Binary(op, Box::new(self.0), Box::new(rhs.0)))
    }
    /// `self >> next`: run this shader, then `next`. `a.then(b).then(c)` is one flat
    /// sequence of three, as the parser makes of `a >> b >> c`.
    pub fn then(self, next: E) -> E {
        let mut parts = match self.0.kind {
            ExprKind::Seq(parts) => parts,
            _ => vec![self.0],
        };
        parts.push(next.0);
        mk(ExprKind::Seq(parts))
    }
    /// `self.swizzle`, e.g. `.x` or `.rgb`.
    pub fn swizzle(self, s: &str) -> E {
        mk(ExprKind::Swizzle(Box::new(self.0), ident(s)))
    }
    /// `self < rhs`.
    pub fn lt(self, rhs: E) -> E {
        self.bin(BinOp::Lt, rhs)
    }
    /// `self > rhs`.
    pub fn gt(self, rhs: E) -> E {
        self.bin(BinOp::Gt, rhs)
    }
    /// `self >= rhs`.
    pub fn ge(self, rhs: E) -> E {
        self.bin(BinOp::Ge, rhs)
    }
    /// `self <= rhs`.
    pub fn le(self, rhs: E) -> E {
        self.bin(BinOp::Le, rhs)
    }
    /// `self == rhs`.
    pub fn equals(self, rhs: E) -> E {
        self.bin(BinOp::Eq, rhs)
    }
    /// `self != rhs`.
    pub fn not_equals(self, rhs: E) -> E {
        self.bin(BinOp::Ne, rhs)
    }
    /// `self && rhs`.
    pub fn and(self, rhs: E) -> E {
        self.bin(BinOp::And, rhs)
    }
    /// `self || rhs`.
    pub fn or(self, rhs: E) -> E {
        self.bin(BinOp::Or, rhs)
    }
}

macro_rules! arith {
    ($tr:ident, $f:ident, $op:ident) => {
        impl ops::$tr for E {
            type Output = E;
            fn $f(self, rhs: E) -> E {
                self.bin(BinOp::$op, rhs)
            }
        }
    };
}
arith!(Add, add, Add);
arith!(Sub, sub, Sub);
arith!(Mul, mul, Mul);
arith!(Div, div, Div);

impl ops::Not for E {
    type Output = E;
    fn not(self) -> E {
        mk(ExprKind::Not(Box::new(self.0)))
    }
}

impl ops::Neg for E {
    type Output = E;
    fn neg(self) -> E {
        mk(ExprKind::Neg(Box::new(self.0)))
    }
}

/// A shader declaration under construction.
#[derive(Clone, Debug)]
pub struct ShaderBuilder {
    decl: ShaderDecl,
    composite: Option<E>,
    stmts: Vec<Stmt>,
}

impl ShaderBuilder {
    /// A shader named `name` with no parameters and an empty body.
    pub fn new(name: &str) -> ShaderBuilder {
        ShaderBuilder {
            decl: ShaderDecl {
                name: ident(name),
                params: Vec::new(),
                body: ShaderBody::Block(Vec::new()),
            },
            composite: None,
            stmts: Vec::new(),
        }
    }
    /// Adds a parameter.
    pub fn param(mut self, name: &str, ty: Type, default: Option<E>) -> ShaderBuilder {
        self.decl.params.push(Param {
            name: ident(name),
            ty: TypeName {
                name: ident(ty.name()),
            },
            default: default.map(|d| d.0),
        });
        self
    }
    /// Makes this a composite shader: `= expr`.
    pub fn composite(mut self, e: E) -> ShaderBuilder {
        self.composite = Some(e);
        self
    }
    /// Adds a statement.
    pub fn stmt(mut self, s: Stmt) -> ShaderBuilder {
        self.stmts.push(s);
        self
    }
    /// `let name = value;`
    pub fn let_(self, name: &str, value: E) -> ShaderBuilder {
        self.stmt(Stmt::Let {
            name: ident(name),
            value: value.0,
        })
    }
    /// `target = value;`
    pub fn assign(self, target: &str, value: E) -> ShaderBuilder {
        self.assign_op(target, AssignOp::Set, value)
    }
    /// `target += value;`
    pub fn add_assign(self, target: &str, value: E) -> ShaderBuilder {
        self.assign_op(target, AssignOp::Add, value)
    }
    /// `target *= value;`
    pub fn mul_assign(self, target: &str, value: E) -> ShaderBuilder {
        self.assign_op(target, AssignOp::Mul, value)
    }
    /// `target op= value;`
    pub fn assign_op(self, target: &str, op: AssignOp, value: E) -> ShaderBuilder {
        self.stmt(Stmt::Assign {
            target: ident(target),
            swizzle: None,
            op,
            value: value.0,
        })
    }
    /// Runs a shader expression as a statement: `shader;`.
    pub fn run(self, shader: E) -> ShaderBuilder {
        self.stmt(Stmt::Expr(shader.0))
    }
    /// The finished declaration.
    pub fn build(self) -> ShaderDecl {
        let mut d = self.decl;
        d.body = match self.composite {
            Some(e) => ShaderBody::Composite(e.0),
            None => ShaderBody::Block(self.stmts),
        };
        d
    }
}

/// Items under construction: shaders, materials, fields.
#[derive(Clone, Debug, Default)]
pub struct Graph {
    /// The items, in order.
    pub items: Vec<Item>,
}

impl Graph {
    /// An empty graph.
    pub fn new() -> Graph {
        Graph::default()
    }
    /// Adds a shader.
    pub fn shader(&mut self, s: ShaderBuilder) -> &mut Graph {
        self.items.push(Item::Shader(s.build()));
        self
    }
    /// Adds `material name = shader;`.
    pub fn material(&mut self, name: &str, shader: E) -> &mut Graph {
        self.items.push(Item::Material {
            name: ident(name),
            body: shader.0,
        });
        self
    }
    /// Adds `field name: ty = default;`.
    pub fn field(&mut self, name: &str, ty: Type, default: E) -> &mut Graph {
        self.items.push(Item::Field {
            name: ident(name),
            ty: TypeName {
                name: ident(ty.name()),
            },
            default: default.0,
        });
        self
    }
}

impl fmt::Display for Graph {
    /// The graph as `.pxl` source, fully parenthesized.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for item in &self.items {
            write_item(f, item)?;
        }
        Ok(())
    }
}

/// Writes an item as source text.
pub fn write_item(f: &mut dyn Write, item: &Item) -> fmt::Result {
    match item {
        Item::Import { path, .. } => writeln!(f, "import {};", quote(path)),
        Item::Field { name, ty, default } => {
            write!(f, "field {}: {} = ", name.name, ty.name.name)?;
            write_expr(f, default)?;
            writeln!(f, ";")
        }
        Item::Material { name, body } => {
            write!(f, "material {} = ", name.name)?;
            write_expr(f, body)?;
            writeln!(f, ";")
        }
        Item::Shader(d) => {
            write!(f, "shader {}(", d.name.name)?;
            for (i, p) in d.params.iter().enumerate() {
                if i > 0 {
                    f.write_str(", ")?;
                }
                write!(f, "{}: {}", p.name.name, p.ty.name.name)?;
                if let Some(e) = &p.default {
                    f.write_str(" = ")?;
                    write_expr(f, e)?;
                }
            }
            f.write_str(")")?;
            match &d.body {
                ShaderBody::Composite(e) => {
                    f.write_str(" = ")?;
                    write_expr(f, e)?;
                    writeln!(f, ";")
                }
                ShaderBody::Block(stmts) => {
                    writeln!(f, " {{")?;
                    write_stmts(f, stmts, 1)?;
                    writeln!(f, "}}")
                }
            }
        }
    }
}

fn write_stmts(f: &mut dyn Write, stmts: &[Stmt], depth: usize) -> fmt::Result {
    let pad = "    ".repeat(depth);
    for s in stmts {
        f.write_str(&pad)?;
        match s {
            Stmt::Let { name, value } => {
                write!(f, "let {} = ", name.name)?;
                write_expr(f, value)?;
                writeln!(f, ";")?;
            }
            Stmt::Assign {
                target,
                swizzle,
                op,
                value,
            } => {
                f.write_str(&target.name)?;
                if let Some(s) = swizzle {
                    write!(f, ".{}", s.name)?;
                }
                let op = match op {
                    AssignOp::Set => "=",
                    AssignOp::Add => "+=",
                    AssignOp::Sub => "-=",
                    AssignOp::Mul => "*=",
                    AssignOp::Div => "/=",
                };
                write!(f, " {op} ")?;
                write_expr(f, value)?;
                writeln!(f, ";")?;
            }
            Stmt::If {
                cond,
                then,
                otherwise,
                ..
            } => {
                f.write_str("if ")?;
                write_expr(f, cond)?;
                writeln!(f, " {{")?;
                write_stmts(f, then, depth + 1)?;
                writeln!(f, "{pad}}} else {{")?;
                write_stmts(f, otherwise, depth + 1)?;
                writeln!(f, "{pad}}}")?;
            }
            Stmt::Expr(e) => {
                write_expr(f, e)?;
                writeln!(f, ";")?;
            }
        }
    }
    Ok(())
}

fn quote(s: &str) -> String {
    let mut out = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\t' => out.push_str("\\t"),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// Writes an expression as source text (parenthesized so it parses back the same).
pub fn write_expr(f: &mut dyn Write, e: &ast::Expr) -> fmt::Result {
    match &e.kind {
        ExprKind::Int(n) => write!(f, "{n}"),
        ExprKind::Float(x) => {
            if x.is_finite() {
                let s = format!("{x:?}");
                if s.contains('.') || s.contains('e') {
                    f.write_str(&s)
                } else {
                    write!(f, "{s}.0")
                }
            } else {
                // Not representable: the lexer reports it as out of range.
                f.write_str("1e999")
            }
        }
        ExprKind::Bool(b) => write!(f, "{b}"),
        ExprKind::Str(s) => f.write_str(&quote(s)),
        ExprKind::Name(n) => f.write_str(n),
        ExprKind::Call { callee, args } => {
            write!(f, "{}(", callee.name)?;
            for (i, a) in args.iter().enumerate() {
                if i > 0 {
                    f.write_str(", ")?;
                }
                if let Some(n) = &a.name {
                    write!(f, "{}: ", n.name)?;
                }
                write_expr(f, &a.value)?;
            }
            f.write_str(")")
        }
        ExprKind::Swizzle(x, s) => {
            f.write_str("(")?;
            write_expr(f, x)?;
            write!(f, ").{}", s.name)
        }
        ExprKind::Neg(x) => {
            f.write_str("(-")?;
            write_expr(f, x)?;
            f.write_str(")")
        }
        ExprKind::Not(x) => {
            f.write_str("(!")?;
            write_expr(f, x)?;
            f.write_str(")")
        }
        ExprKind::Binary(op, a, b) => {
            f.write_str("(")?;
            write_expr(f, a)?;
            write!(f, " {} ", op.symbol())?;
            write_expr(f, b)?;
            f.write_str(")")
        }
        ExprKind::Seq(parts) => {
            f.write_str("(")?;
            for (i, part) in parts.iter().enumerate() {
                if i > 0 {
                    f.write_str(" >> ")?;
                }
                write_expr(f, part)?;
            }
            f.write_str(")")
        }
        ExprKind::If(c, t, o) => {
            f.write_str("(if ")?;
            write_expr(f, c)?;
            f.write_str(" then ")?;
            write_expr(f, t)?;
            if let Some(o) = o {
                f.write_str(" else ")?;
                write_expr(f, o)?;
            }
            f.write_str(")")
        }
        ExprKind::While { cond, max, body } => {
            f.write_str("(while ")?;
            write_expr(f, cond)?;
            if let Some((n, _)) = max {
                write!(f, " max {n}")?;
            }
            f.write_str(" do ")?;
            write_expr(f, body)?;
            f.write_str(")")
        }
        ExprKind::EachLight(b) => {
            f.write_str("each_light(")?;
            write_expr(f, b)?;
            f.write_str(")")
        }
        ExprKind::SampleLights { count, body } => {
            write!(f, "sample_lights({}, ", count.0)?;
            write_expr(f, body)?;
            f.write_str(")")
        }
    }
}
