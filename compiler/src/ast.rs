//! The syntax tree of a `.pxl` file.

use crate::diag::Span;

/// A name with its span.
#[derive(Clone, Debug, PartialEq)]
pub struct Ident {
    /// The name.
    pub name: String,
    /// Where it is written.
    pub span: Span,
}

/// A written type: `float`, `vec3`, `shader`, …
#[derive(Clone, Debug, PartialEq)]
pub struct TypeName {
    /// The type's name as written.
    pub name: Ident,
}

/// A top-level item.
#[derive(Clone, Debug, PartialEq)]
pub enum Item {
    /// `import "file.pxl";`
    Import {
        /// The path as written.
        path: String,
        /// The string's span.
        span: Span,
    },
    /// `field name: type = default;`
    Field {
        /// The field's name.
        name: Ident,
        /// Its type.
        ty: TypeName,
        /// The value it starts with.
        default: Expr,
    },
    /// `shader name(params) { body }` or `shader name(params) = expr;`
    Shader(ShaderDecl),
    /// `material name = expr;`
    Material {
        /// The material's name.
        name: Ident,
        /// The shader it binds.
        body: Expr,
    },
}

/// A shader declaration.
#[derive(Clone, Debug, PartialEq)]
pub struct ShaderDecl {
    /// Its name.
    pub name: Ident,
    /// Its parameters.
    pub params: Vec<Param>,
    /// Its body.
    pub body: ShaderBody,
}

/// A shader parameter.
#[derive(Clone, Debug, PartialEq)]
pub struct Param {
    /// The name.
    pub name: Ident,
    /// The type.
    pub ty: TypeName,
    /// The default, evaluated at the call when the argument is left out.
    pub default: Option<Expr>,
}

/// What a shader does.
#[derive(Clone, Debug, PartialEq)]
pub enum ShaderBody {
    /// A primitive shader: statements.
    Block(Vec<Stmt>),
    /// A composite shader: a shader expression.
    Composite(Expr),
}

/// Assignment operators.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum AssignOp {
    /// `=`
    Set,
    /// `+=`
    Add,
    /// `-=`
    Sub,
    /// `*=`
    Mul,
    /// `/=`
    Div,
}

/// A statement of a primitive shader.
#[derive(Clone, Debug, PartialEq)]
pub enum Stmt {
    /// `let name = expr;`
    Let {
        /// The local's name.
        name: Ident,
        /// Its value.
        value: Expr,
    },
    /// `target[.swizzle] op= expr;`
    Assign {
        /// The field or local assigned.
        target: Ident,
        /// A swizzle of the target, e.g. `x` in `uv.x = …`.
        swizzle: Option<Ident>,
        /// The operator.
        op: AssignOp,
        /// The value.
        value: Expr,
    },
    /// `if cond { … } else { … }`
    If {
        /// The condition.
        cond: Expr,
        /// Runs where it holds.
        then: Vec<Stmt>,
        /// Runs where it does not.
        otherwise: Vec<Stmt>,
        /// The `if` keyword.
        span: Span,
    },
    /// An expression run for its effect: a shader call such as `lambert();`.
    Expr(Expr),
}

/// Binary operators, loosest first in the grammar (the sequence `>>`, looser still, is
/// [`ExprKind::Seq`]).
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum BinOp {
    /// `||` / `or`
    Or,
    /// `&&` / `and`
    And,
    /// `==`
    Eq,
    /// `!=`
    Ne,
    /// `<`
    Lt,
    /// `<=`
    Le,
    /// `>`
    Gt,
    /// `>=`
    Ge,
    /// `+`
    Add,
    /// `-`
    Sub,
    /// `*`
    Mul,
    /// `/`
    Div,
    /// `%`
    Mod,
}

impl BinOp {
    /// The operator as written.
    pub fn symbol(self) -> &'static str {
        match self {
            BinOp::Or => "||",
            BinOp::And => "&&",
            BinOp::Eq => "==",
            BinOp::Ne => "!=",
            BinOp::Lt => "<",
            BinOp::Le => "<=",
            BinOp::Gt => ">",
            BinOp::Ge => ">=",
            BinOp::Add => "+",
            BinOp::Sub => "-",
            BinOp::Mul => "*",
            BinOp::Div => "/",
            BinOp::Mod => "%",
        }
    }
}

/// An argument of a call, positional or named.
#[derive(Clone, Debug, PartialEq)]
pub struct Arg {
    /// `name:` for a named argument.
    pub name: Option<Ident>,
    /// The value.
    pub value: Expr,
}

/// An expression (values and shaders share one grammar).
#[derive(Clone, Debug, PartialEq)]
pub struct Expr {
    /// What it is.
    pub kind: ExprKind,
    /// Where it is.
    pub span: Span,
}

/// The kinds of expression.
#[derive(Clone, Debug, PartialEq)]
pub enum ExprKind {
    /// An integer literal.
    Int(i64),
    /// A float literal.
    Float(f64),
    /// `true` / `false`
    Bool(bool),
    /// A string literal.
    Str(String),
    /// A name: local, parameter, field or a shader without arguments.
    Name(String),
    /// `callee(args)`
    Call {
        /// The function, constructor or shader called.
        callee: Ident,
        /// The arguments.
        args: Vec<Arg>,
    },
    /// `expr.swizzle`
    Swizzle(Box<Expr>, Ident),
    /// `-expr`
    Neg(Box<Expr>),
    /// `!expr` / `not expr`
    Not(Box<Expr>),
    /// `a op b`
    Binary(BinOp, Box<Expr>, Box<Expr>),
    /// `a >> b >> …`: two or more shaders run in order. Flat, not a chain of pairs: a
    /// sequence's length is not nesting, and no walk of the tree recurses per element.
    Seq(Vec<Expr>),
    /// `if cond then a [else b]`: a shader, or a value when both branches are values.
    If(Box<Expr>, Box<Expr>, Option<Box<Expr>>),
    /// `while cond [max N] do body`
    While {
        /// The loop condition.
        cond: Box<Expr>,
        /// The literal bound, if written.
        max: Option<(i64, Span)>,
        /// The shader repeated.
        body: Box<Expr>,
    },
    /// `each_light(body)`
    EachLight(Box<Expr>),
    /// `sample_lights(count, body)`: `count` lights drawn by their importance at the shading
    /// point, each weighted by the inverse of its probability.
    SampleLights {
        /// The literal number of lights drawn per shading point.
        count: (i64, Span),
        /// The shader run for each drawn light.
        body: Box<Expr>,
    },
}
