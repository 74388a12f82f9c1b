//! The recursive-descent parser. It recovers at item and statement boundaries so one run
//! reports several errors, and it limits nesting so no input overflows the stack.

use crate::ast::*;
use crate::diag::{Diagnostic, Span};
use crate::lexer::{Tok, Token};

/// Deepest expression or block nesting accepted.
pub const MAX_NESTING: usize = 200;

const KEYWORDS: &[&str] = &[
    "shader", "material", "field", "import", "let", "if", "then", "else", "while", "do", "true",
    "false", "and", "or", "not",
];

/// Parses a token stream into items; errors are appended to `errors`.
pub fn parse(tokens: &[Token], errors: &mut Vec<Diagnostic>) -> Vec<Item> {
    let mut p = Parser {
        toks: tokens,
        pos: 0,
        errors,
        depth: 0,
    };
    let mut items = Vec::new();
    while !p.at_eof() {
        let before = p.pos;
        p.depth = 0;
        match p.item() {
            Ok(item) => items.push(item),
            Err(()) => p.recover_item(),
        }
        if p.pos == before {
            p.pos += 1;
        }
    }
    items
}

/// Parses a token stream that must be exactly one shader expression (a scene material's
/// `shader` string): anything after the expression is an error. `None` if it has errors.
pub fn parse_expr(tokens: &[Token], errors: &mut Vec<Diagnostic>) -> Option<Expr> {
    let mut p = Parser {
        toks: tokens,
        pos: 0,
        errors,
        depth: 0,
    };
    if p.at_eof() {
        p.errors.push(
            Diagnostic::error(
                p.span(),
                "the shader expression is empty",
                "expected a shader",
            )
            .with_help("write a shader expression such as `lambert()`"),
        );
        return None;
    }
    let e = p.expr().ok()?;
    if !p.at_eof() {
        let found = p.peek().describe();
        let span = p.span();
        p.errors.push(
            Diagnostic::error(
                span,
                format!("expected the end of the shader expression, found {found}"),
                "nothing may follow the expression",
            )
            .with_help("a material's shader is one expression; join shaders with `>>`, and define materials and shaders in a shader file"),
        );
        return None;
    }
    Some(e)
}

struct Parser<'a> {
    toks: &'a [Token],
    pos: usize,
    errors: &'a mut Vec<Diagnostic>,
    depth: usize,
}

type PResult<T> = Result<T, ()>;

impl Parser<'_> {
    fn peek(&self) -> &Tok {
        &self.toks[self.pos.min(self.toks.len() - 1)].tok
    }
    fn peek_at(&self, n: usize) -> &Tok {
        &self.toks[(self.pos + n).min(self.toks.len() - 1)].tok
    }
    fn span(&self) -> Span {
        self.toks[self.pos.min(self.toks.len() - 1)].span
    }
    fn prev_span(&self) -> Span {
        self.toks[self.pos.saturating_sub(1).min(self.toks.len() - 1)].span
    }
    fn at_eof(&self) -> bool {
        matches!(self.peek(), Tok::Eof)
    }
    fn bump(&mut self) -> Token {
        let t = self.toks[self.pos.min(self.toks.len() - 1)].clone();
        if self.pos < self.toks.len() - 1 {
            self.pos += 1;
        }
        t
    }
    fn is_punct(&self, p: &str) -> bool {
        matches!(self.peek(), Tok::Punct(q) if *q == p)
    }
    fn is_kw(&self, k: &str) -> bool {
        matches!(self.peek(), Tok::Ident(s) if s == k)
    }
    fn eat_punct(&mut self, p: &str) -> bool {
        if self.is_punct(p) {
            self.bump();
            true
        } else {
            false
        }
    }
    fn eat_kw(&mut self, k: &str) -> bool {
        if self.is_kw(k) {
            self.bump();
            true
        } else {
            false
        }
    }
    fn error_expected(&mut self, what: &str) {
        let found = self.peek().describe();
        let span = self.span();
        self.errors.push(Diagnostic::error(
            span,
            format!("expected {what}, found {found}"),
            format!("expected {what}"),
        ));
    }
    fn expect_punct(&mut self, p: &str) -> PResult<Span> {
        if self.is_punct(p) {
            Ok(self.bump().span)
        } else {
            let found = self.peek().describe();
            let span = self.span();
            let mut d = Diagnostic::error(
                span,
                format!("expected `{p}`, found {found}"),
                format!("expected `{p}`"),
            );
            if p == ";" {
                d = d.with_help("statements and items end with `;`");
            }
            self.errors.push(d);
            Err(())
        }
    }
    fn expect_kw(&mut self, k: &str) -> PResult<()> {
        if self.eat_kw(k) {
            Ok(())
        } else {
            self.error_expected(&format!("`{k}`"));
            Err(())
        }
    }
    fn ident(&mut self, what: &str) -> PResult<Ident> {
        match self.peek().clone() {
            Tok::Ident(name) if !KEYWORDS.contains(&name.as_str()) => {
                let span = self.bump().span;
                Ok(Ident { name, span })
            }
            Tok::Ident(name) => {
                let span = self.span();
                self.errors.push(
                    Diagnostic::error(
                        span,
                        format!("expected {what}, found keyword `{name}`"),
                        "this is a reserved word",
                    )
                    .with_help("choose another name"),
                );
                Err(())
            }
            _ => {
                self.error_expected(what);
                Err(())
            }
        }
    }
    fn enter(&mut self) -> PResult<()> {
        self.depth += 1;
        if self.depth > MAX_NESTING {
            let span = self.span();
            self.errors.push(
                Diagnostic::error(
                    span,
                    "nesting too deep",
                    format!("more than {MAX_NESTING} levels of nesting"),
                )
                .with_help("split the expression with `let` or into several shaders"),
            );
            self.depth -= 1;
            return Err(());
        }
        Ok(())
    }
    fn leave(&mut self) {
        self.depth -= 1;
    }

    /// Skips to the start of the next item.
    fn recover_item(&mut self) {
        let mut depth = 0i32;
        while !self.at_eof() {
            match self.peek() {
                Tok::Punct("{") | Tok::Punct("(") => depth += 1,
                Tok::Punct("}") | Tok::Punct(")") => {
                    depth -= 1;
                    if depth <= 0 && self.is_punct("}") {
                        self.bump();
                        if depth < 0 || !self.is_punct(";") {
                            return;
                        }
                    }
                }
                Tok::Punct(";") if depth <= 0 => {
                    self.bump();
                    return;
                }
                Tok::Ident(k)
                    if depth <= 0
                        && matches!(k.as_str(), "shader" | "material" | "field" | "import") =>
                {
                    return
                }
                _ => {}
            }
            self.bump();
        }
    }

    /// Skips to the end of the current statement inside a block.
    fn recover_stmt(&mut self) {
        let mut depth = 0i32;
        while !self.at_eof() {
            match self.peek() {
                Tok::Punct("{") | Tok::Punct("(") => depth += 1,
                Tok::Punct(")") => depth -= 1,
                Tok::Punct("}") => {
                    if depth <= 0 {
                        return;
                    }
                    depth -= 1;
                }
                Tok::Punct(";") if depth <= 0 => {
                    self.bump();
                    return;
                }
                Tok::Ident(k) if depth <= 0 && matches!(k.as_str(), "shader" | "material") => {
                    return
                }
                _ => {}
            }
            self.bump();
        }
    }

    fn item(&mut self) -> PResult<Item> {
        if self.eat_kw("import") {
            let span = self.span();
            let path = match self.peek().clone() {
                Tok::Str(s) => {
                    self.bump();
                    s
                }
                _ => {
                    self.error_expected("a file name in quotes");
                    return Err(());
                }
            };
            self.expect_punct(";")?;
            return Ok(Item::Import { path, span });
        }
        if self.eat_kw("field") {
            let name = self.ident("a field name")?;
            self.expect_punct(":")?;
            let ty = self.type_name()?;
            self.expect_punct("=")?;
            let default = self.expr()?;
            self.expect_punct(";")?;
            return Ok(Item::Field { name, ty, default });
        }
        if self.eat_kw("material") {
            let name = self.ident("a material name")?;
            self.expect_punct("=")?;
            let body = self.expr()?;
            self.expect_punct(";")?;
            return Ok(Item::Material { name, body });
        }
        if self.eat_kw("shader") {
            let name = self.ident("a shader name")?;
            let mut params = Vec::new();
            if self.eat_punct("(") {
                while !self.is_punct(")") {
                    let pname = self.ident("a parameter name")?;
                    self.expect_punct(":")?;
                    let ty = self.type_name()?;
                    let default = if self.eat_punct("=") {
                        Some(self.expr()?)
                    } else {
                        None
                    };
                    params.push(Param {
                        name: pname,
                        ty,
                        default,
                    });
                    if !self.eat_punct(",") {
                        break;
                    }
                }
                self.expect_punct(")")?;
            }
            let body = if self.is_punct("{") {
                ShaderBody::Block(self.block()?)
            } else if self.eat_punct("=") {
                let e = self.expr()?;
                self.expect_punct(";")?;
                ShaderBody::Composite(e)
            } else {
                self.error_expected("`{` or `=` after the parameters");
                return Err(());
            };
            return Ok(Item::Shader(ShaderDecl { name, params, body }));
        }
        self.errors.push(
            Diagnostic::error(
                self.span(),
                format!("expected an item, found {}", self.peek().describe()),
                "expected `shader`, `material`, `field` or `import`",
            )
            .with_help("statements belong inside a shader body `shader name() { … }`"),
        );
        Err(())
    }

    fn type_name(&mut self) -> PResult<TypeName> {
        match self.peek().clone() {
            Tok::Ident(name) => {
                let span = self.bump().span;
                Ok(TypeName {
                    name: Ident { name, span },
                })
            }
            _ => {
                self.error_expected("a type");
                Err(())
            }
        }
    }

    fn block(&mut self) -> PResult<Vec<Stmt>> {
        let open = self.expect_punct("{")?;
        self.enter()?;
        let mut stmts = Vec::new();
        loop {
            if self.is_punct("}") {
                self.bump();
                break;
            }
            if self.at_eof() || self.is_kw("shader") || self.is_kw("material") {
                self.errors.push(
                    Diagnostic::error(self.span(), "unclosed block", "expected `}` before this")
                        .with_secondary(open, "the block opened here"),
                );
                self.leave();
                return Err(());
            }
            let before = self.pos;
            match self.stmt() {
                Ok(s) => stmts.push(s),
                Err(()) => {
                    self.recover_stmt();
                    if self.pos == before {
                        self.bump();
                    }
                }
            }
        }
        self.leave();
        Ok(stmts)
    }

    fn stmt(&mut self) -> PResult<Stmt> {
        if self.eat_kw("let") {
            let name = self.ident("a variable name")?;
            self.expect_punct("=")?;
            let value = self.expr()?;
            self.expect_punct(";")?;
            return Ok(Stmt::Let { name, value });
        }
        if self.is_kw("if") && !self.if_is_expression() {
            let span = self.bump().span;
            return self.if_stmt(span);
        }
        let assign_at = |p: &Parser, n: usize| -> Option<AssignOp> {
            match p.peek_at(n) {
                Tok::Punct("=") => Some(AssignOp::Set),
                Tok::Punct("+=") => Some(AssignOp::Add),
                Tok::Punct("-=") => Some(AssignOp::Sub),
                Tok::Punct("*=") => Some(AssignOp::Mul),
                Tok::Punct("/=") => Some(AssignOp::Div),
                _ => None,
            }
        };
        if let Tok::Ident(_) = self.peek() {
            let swz = matches!(self.peek_at(1), Tok::Punct("."))
                && matches!(self.peek_at(2), Tok::Ident(_));
            let op = if swz {
                assign_at(self, 3)
            } else {
                assign_at(self, 1)
            };
            if let Some(op) = op {
                let target = self.ident("a field or variable")?;
                let swizzle = if swz {
                    self.bump();
                    Some(self.ident("a swizzle")?)
                } else {
                    None
                };
                self.bump();
                let value = self.expr()?;
                self.expect_punct(";")?;
                return Ok(Stmt::Assign {
                    target,
                    swizzle,
                    op,
                    value,
                });
            }
        }
        let e = self.expr()?;
        self.expect_punct(";")?;
        Ok(Stmt::Expr(e))
    }

    /// `if c then …` inside a block is an expression statement; `if c { … }` a statement.
    fn if_is_expression(&self) -> bool {
        let mut depth = 0i32;
        let mut n = 1;
        loop {
            match self.peek_at(n) {
                Tok::Eof => return false,
                Tok::Punct("(") => depth += 1,
                Tok::Punct(")") => depth -= 1,
                Tok::Punct("{") if depth <= 0 => return false,
                Tok::Punct(";") => return true,
                Tok::Ident(k) if depth <= 0 && k == "then" => return true,
                _ => {}
            }
            n += 1;
        }
    }

    fn if_stmt(&mut self, span: Span) -> PResult<Stmt> {
        let cond = self.expr()?;
        let then = self.block()?;
        let otherwise = if self.eat_kw("else") {
            if self.is_kw("if") {
                let s = self.bump().span;
                vec![self.if_stmt(s)?]
            } else {
                self.block()?
            }
        } else {
            Vec::new()
        };
        Ok(Stmt::If {
            cond,
            then,
            otherwise,
            span,
        })
    }

    fn expr(&mut self) -> PResult<Expr> {
        let saved = self.depth;
        self.enter()?;
        let r = self.seq();
        self.depth = saved;
        r
    }

    /// `a >> b >> …` as one flat [`ExprKind::Seq`]: every element is parsed at the same
    /// depth, so a long sequence is accepted (its length is not nesting) while each element's
    /// own nesting stays bounded.
    fn seq(&mut self) -> PResult<Expr> {
        let base = self.depth;
        let first = self.or()?;
        if !self.is_punct(">>") {
            return Ok(first);
        }
        let mut parts = vec![first];
        while self.eat_punct(">>") {
            self.depth = base;
            parts.push(self.or()?);
        }
        self.depth = base;
        let span = parts[0].span.to(parts[parts.len() - 1].span);
        Ok(Expr {
            kind: ExprKind::Seq(parts),
            span,
        })
    }

    fn or(&mut self) -> PResult<Expr> {
        let base = self.depth;
        let mut lhs = self.and()?;
        while self.eat_punct("||") || self.eat_kw("or") {
            self.depth = self.depth.max(base);
            self.enter()?;
            let level = self.depth;
            let rhs = self.and()?;
            self.depth = level;
            lhs = bin(BinOp::Or, lhs, rhs);
        }
        Ok(lhs)
    }

    fn and(&mut self) -> PResult<Expr> {
        let base = self.depth;
        let mut lhs = self.cmp()?;
        while self.eat_punct("&&") || self.eat_kw("and") {
            self.depth = self.depth.max(base);
            self.enter()?;
            let level = self.depth;
            let rhs = self.cmp()?;
            self.depth = level;
            lhs = bin(BinOp::And, lhs, rhs);
        }
        Ok(lhs)
    }

    fn cmp(&mut self) -> PResult<Expr> {
        let lhs = self.add()?;
        let op = match self.peek() {
            Tok::Punct("==") => BinOp::Eq,
            Tok::Punct("!=") => BinOp::Ne,
            Tok::Punct("<") => BinOp::Lt,
            Tok::Punct("<=") => BinOp::Le,
            Tok::Punct(">") => BinOp::Gt,
            Tok::Punct(">=") => BinOp::Ge,
            _ => return Ok(lhs),
        };
        self.bump();
        let rhs = self.add()?;
        Ok(bin(op, lhs, rhs))
    }

    fn add(&mut self) -> PResult<Expr> {
        let base = self.depth;
        let mut lhs = self.mul()?;
        loop {
            let op = match self.peek() {
                Tok::Punct("+") => BinOp::Add,
                Tok::Punct("-") => BinOp::Sub,
                _ => return Ok(lhs),
            };
            self.bump();
            self.depth = self.depth.max(base);
            self.enter()?;
            let level = self.depth;
            let rhs = self.mul()?;
            self.depth = level;
            lhs = bin(op, lhs, rhs);
        }
    }

    fn mul(&mut self) -> PResult<Expr> {
        let base = self.depth;
        let mut lhs = self.unary()?;
        loop {
            let op = match self.peek() {
                Tok::Punct("*") => BinOp::Mul,
                Tok::Punct("/") => BinOp::Div,
                Tok::Punct("%") => BinOp::Mod,
                _ => return Ok(lhs),
            };
            self.bump();
            self.depth = self.depth.max(base);
            self.enter()?;
            let level = self.depth;
            let rhs = self.unary()?;
            self.depth = level;
            lhs = bin(op, lhs, rhs);
        }
    }

    fn unary(&mut self) -> PResult<Expr> {
        let start = self.span();
        if self.eat_punct("-") {
            self.enter()?;
            let e = self.unary()?;
            let span = start.to(e.span);
            return Ok(Expr {
                kind: ExprKind::Neg(Box::new(e)),
                span,
            });
        }
        if self.eat_punct("!") || self.eat_kw("not") {
            self.enter()?;
            let e = self.unary()?;
            let span = start.to(e.span);
            return Ok(Expr {
                kind: ExprKind::Not(Box::new(e)),
                span,
            });
        }
        let mut e = self.primary()?;
        while self.eat_punct(".") {
            self.enter()?;
            let sw = self.ident("a swizzle such as `x` or `rgb`")?;
            let span = e.span.to(sw.span);
            e = Expr {
                kind: ExprKind::Swizzle(Box::new(e), sw),
                span,
            };
        }
        Ok(e)
    }

    fn primary(&mut self) -> PResult<Expr> {
        let start = self.span();
        let kind = match self.peek().clone() {
            Tok::Int(n) => {
                self.bump();
                ExprKind::Int(n)
            }
            Tok::Float(x) => {
                self.bump();
                ExprKind::Float(x)
            }
            Tok::Str(s) => {
                self.bump();
                ExprKind::Str(s)
            }
            Tok::Punct("(") => {
                self.bump();
                let e = self.expr()?;
                self.expect_punct(")")?;
                return Ok(Expr {
                    kind: e.kind,
                    span: start.to(self.prev_span()),
                });
            }
            Tok::Ident(k) if k == "true" || k == "false" => {
                self.bump();
                ExprKind::Bool(k == "true")
            }
            Tok::Ident(k) if k == "if" => {
                self.bump();
                let cond = self.expr()?;
                self.expect_kw("then")?;
                self.enter()?;
                // `then … else` is delimited, so a sequence needs no parentheses there.
                let then = self.seq();
                self.leave();
                let then = then?;
                let otherwise = if self.eat_kw("else") {
                    self.enter()?;
                    let e = self.or();
                    self.leave();
                    Some(Box::new(e?))
                } else {
                    None
                };
                ExprKind::If(Box::new(cond), Box::new(then), otherwise)
            }
            Tok::Ident(k) if k == "while" => {
                self.bump();
                let cond = self.expr()?;
                let max = if self.is_kw("max") && !matches!(self.peek_at(1), Tok::Punct("(")) {
                    self.bump();
                    match self.peek().clone() {
                        Tok::Int(n) => Some((n, self.bump().span)),
                        _ => {
                            self.error_expected("a whole-number loop bound after `max`");
                            return Err(());
                        }
                    }
                } else {
                    None
                };
                self.expect_kw("do")?;
                self.enter()?;
                let body = self.or();
                self.leave();
                ExprKind::While {
                    cond: Box::new(cond),
                    max,
                    body: Box::new(body?),
                }
            }
            Tok::Ident(_) => {
                let callee = self.ident("an expression")?;
                if self.eat_punct("(") {
                    let mut args = Vec::new();
                    while !self.is_punct(")") {
                        let name = if matches!(self.peek(), Tok::Ident(_))
                            && matches!(self.peek_at(1), Tok::Punct(":"))
                        {
                            let n = self.ident("an argument name")?;
                            self.bump();
                            Some(n)
                        } else {
                            None
                        };
                        let value = self.expr()?;
                        args.push(Arg { name, value });
                        if !self.eat_punct(",") {
                            break;
                        }
                    }
                    self.expect_punct(")")?;
                    if callee.name == "each_light" && args.len() == 1 && args[0].name.is_none() {
                        let body = args.pop().map(|a| a.value);
                        if let Some(body) = body {
                            return Ok(Expr {
                                kind: ExprKind::EachLight(Box::new(body)),
                                span: start.to(self.prev_span()),
                            });
                        }
                    }
                    if callee.name == "sample_lights" && args.iter().all(|a| a.name.is_none()) {
                        if let [count, body] = args.as_slice() {
                            if let ExprKind::Int(n) = count.value.kind {
                                return Ok(Expr {
                                    kind: ExprKind::SampleLights {
                                        count: (n, count.value.span),
                                        body: Box::new(body.value.clone()),
                                    },
                                    span: start.to(self.prev_span()),
                                });
                            }
                        }
                    }
                    ExprKind::Call { callee, args }
                } else {
                    ExprKind::Name(callee.name)
                }
            }
            _ => {
                self.error_expected("an expression");
                return Err(());
            }
        };
        Ok(Expr {
            kind,
            span: start.to(self.prev_span()),
        })
    }
}

fn bin(op: BinOp, lhs: Expr, rhs: Expr) -> Expr {
    let span = lhs.span.to(rhs.span);
    Expr {
        kind: ExprKind::Binary(op, Box::new(lhs), Box::new(rhs)),
        span,
    }
}
