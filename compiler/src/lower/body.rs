//! Statements of primitive shaders and value expressions.

use super::*;

impl<'a, 's> Lowerer<'a, 's> {
    // ---- statements --------------------------------------------------------------------------

    pub(super) fn stmts(&mut self, stmts: &'a [Stmt], env: &mut Env<'a>) {
        let reassigned = reassigned_lets(stmts).0;
        for (i, s) in stmts.iter().enumerate() {
            match s {
                Stmt::Let { name, value } => {
                    let b = match self.expr(value, env) {
                        Lowered::Val(v) => {
                            if reassigned[i] {
                                let ty = self.f.ty(v);
                                let var = self.f.var(&name.name, ty);
                                self.store_to(Storage::Var(var), v);
                                Binding::Var(var)
                            } else {
                                Binding::Val(v)
                            }
                        }
                        Lowered::Str(s) => Binding::Str(s),
                        Lowered::Shader(c) => Binding::Shader(c),
                        Lowered::Error => Binding::Error,
                    };
                    env.insert_mut(name.name.clone(), b);
                }
                Stmt::Assign {
                    target,
                    swizzle,
                    op,
                    value,
                } => self.assign(target, swizzle.as_ref(), *op, value, env),
                Stmt::If {
                    cond,
                    then,
                    otherwise,
                    ..
                } => {
                    let c = self.value_of(cond, env, Type::Bool);
                    let folded = if self.mode == Mode::Lower {
                        c.and_then(|c| self.const_bool(c))
                    } else {
                        None
                    };
                    match folded {
                        Some(true) => self.stmts(then, &mut env.clone()),
                        Some(false) => self.stmts(otherwise, &mut env.clone()),
                        None => {
                            let t = self.block(|s| s.stmts(then, &mut env.clone()));
                            let o = self.block(|s| s.stmts(otherwise, &mut env.clone()));
                            if let Some(cond) = c {
                                self.push(IrStmt::If {
                                    cond,
                                    then: t,
                                    otherwise: o,
                                });
                            }
                        }
                    }
                }
                Stmt::Expr(e) => {
                    if self.is_shader_expr(e, env) {
                        self.run_expr(e, env);
                    } else {
                        match self.expr(e, env) {
                            Lowered::Error => {}
                            _ => self.error(
                                Diagnostic::error(
                                    e.span,
                                    "this expression does nothing",
                                    "its value is not used",
                                )
                                .with_help(
                                    "assign it to a field (`C = …;`) or a local (`let x = …;`)",
                                ),
                            ),
                        }
                    }
                }
            }
        }
    }

    fn assign(
        &mut self,
        target: &'a Ident,
        swizzle: Option<&'a Ident>,
        op: AssignOp,
        value: &'a Expr,
        env: &Env<'a>,
    ) {
        let storage = match env.get(&target.name) {
            Some(Binding::Var(v)) => Some(Storage::Var(*v)),
            Some(Binding::Error) => return,
            Some(_) if !self.is_field(&target.name, target.span) => {
                self.error(
                    Diagnostic::error(
                        target.span,
                        format!("cannot assign to `{}`", target.name),
                        "parameters and shaders are read-only",
                    )
                    .with_help(format!(
                        "copy it into a local first: `let {0}2 = {0};`",
                        target.name
                    )),
                );
                return;
            }
            _ => None,
        };
        let storage = match storage {
            Some(s) => s,
            None => {
                if let Some(b) = poxel_vm::builtin_field(&target.name) {
                    let id = self.f.field(&target.name, Type::of_field(b.ty));
                    Storage::Field(id)
                } else if self.syms.has_field(&target.name, target.span) {
                    self.field_storage(&target.name, target.span)
                } else {
                    self.unknown_name(&target.name, target.span, env, "field or variable");
                    let _ = self.any_value(value, env);
                    return;
                }
            }
        };
        let tty = self.f.storage_ty(storage);
        let (comps, part_ty) = match swizzle {
            None => (None, tty),
            Some(sw) => match self.swizzle_comps(tty, sw) {
                Some((c, t)) => {
                    if has_duplicates(&c) {
                        self.error(Diagnostic::error(
                            sw.span,
                            "a component is assigned twice",
                            "repeated component",
                        ));
                        return;
                    }
                    (Some(c), t)
                }
                None => return,
            },
        };
        let Some(mut v) = self.any_value(value, env) else {
            return;
        };
        if op != AssignOp::Set {
            let cur = self.load(storage);
            let cur = match &comps {
                Some(c) => self.swizzle(cur, part_ty, c),
                None => cur,
            };
            let bop = match op {
                AssignOp::Add => BinOp::Add,
                AssignOp::Sub => BinOp::Sub,
                AssignOp::Mul => BinOp::Mul,
                _ => BinOp::Div,
            };
            match self.arith(bop, cur, v, value.span) {
                Some(r) => v = r,
                None => return,
            }
        }
        let found = self.f.ty(v);
        let Some(v) = self.coerce(v, part_ty) else {
            self.mismatch(
                value.span,
                part_ty,
                found,
                &format!("assigning to `{}`", target.name),
            );
            return;
        };
        let v = match comps {
            None => v,
            Some(c) => {
                // Rebuild the whole value with the assigned components replaced.
                let cur = self.load(storage);
                let mut parts: SmallVec<[Value; 4]> = SmallVec::new();
                for k in 0..tty.width() as u8 {
                    let part = match c.iter().position(|&x| x == k) {
                        Some(_) if c.len() == 1 => v,
                        Some(j) => self.swizzle(v, Type::Float, &[j as u8]),
                        None => self.swizzle(cur, Type::Float, &[k]),
                    };
                    parts.push(part);
                }
                self.emit(tty, Inst::Construct(parts))
            }
        };
        self.store_to(storage, v);
    }

    /// Components and result type of swizzle `sw` on a value of type `ty`.
    fn swizzle_comps(&mut self, ty: Type, sw: &Ident) -> Option<(SmallVec<[u8; 4]>, Type)> {
        let n = ty.width();
        if !matches!(ty, Type::Vec2 | Type::Vec3 | Type::Color | Type::Vec4) {
            if ty != Type::Error {
                self.error(
                    Diagnostic::error(
                        sw.span,
                        format!("`{ty}` has no components"),
                        "swizzle of a non-vector",
                    )
                    .with_help("swizzles such as `.x` or `.rgb` apply to vec2, vec3 and color"),
                );
            }
            return None;
        }
        let mut comps = SmallVec::new();
        for ch in sw.name.chars() {
            let k = match ch {
                'x' | 'r' => 0,
                'y' | 'g' => 1,
                'z' | 'b' => 2,
                'w' | 'a' => 3,
                _ => 9,
            };
            if k >= n || sw.name.len() > 4 {
                self.error(
                    Diagnostic::error(
                        sw.span,
                        format!("no component `{}` in `{ty}`", sw.name),
                        "unknown component",
                    )
                    .with_help(format!(
                        "a `{ty}` has components {}",
                        ["x", "y", "z", "w"][..n.min(4)].join(", ")
                    )),
                );
                return None;
            }
            comps.push(k as u8);
        }
        let rty = match comps.len() {
            1 => Type::Float,
            2 => Type::Vec2,
            3 if ty == Type::Color || (ty == Type::Vec4 && sw.name.starts_with('r')) => Type::Color,
            3 => Type::Vec3,
            _ => Type::Vec4,
        };
        Some((comps, rty))
    }

    // ---- expressions -------------------------------------------------------------------------

    /// Lowers an expression: a value, a string, or a shader (not yet run).
    pub fn expr(&mut self, e: &'a Expr, env: &Env<'a>) -> Lowered<'a> {
        let is_shader = self.is_shader_expr(e, env);
        self.prefer_value.set(false);
        if is_shader {
            return Lowered::Shader(Rc::new(Closure {
                expr: Some(e),
                env: env.clone(),
            }));
        }
        match &e.kind {
            ExprKind::Int(n) => Lowered::Val(self.cconst(Type::Int, &[*n as f32])),
            ExprKind::Float(x) => Lowered::Val(self.cf(*x as f32)),
            ExprKind::Bool(b) => Lowered::Val(self.cconst(Type::Bool, &[*b as u8 as f32])),
            ExprKind::Str(s) => {
                self.string_spans.entry(s.clone()).or_insert(e.span);
                Lowered::Str(Some(s.clone()))
            }
            ExprKind::Name(n) => self.name(n, e.span, env),
            ExprKind::Call { callee, args } => self.call(callee, args, e.span, env),
            ExprKind::Swizzle(x, sw) => {
                let Some(v) = self.any_value(x, env) else {
                    return Lowered::Error;
                };
                let ty = self.f.ty(v);
                match self.swizzle_comps(ty, sw) {
                    Some((c, t)) => Lowered::Val(self.swizzle(v, t, &c)),
                    None => Lowered::Error,
                }
            }
            ExprKind::Neg(x) => {
                let Some(v) = self.any_value(x, env) else {
                    return Lowered::Error;
                };
                let ty = self.f.ty(v);
                if !ty.is_numeric() {
                    self.error(
                        Diagnostic::error(
                            x.span,
                            format!("cannot negate a `{ty}`"),
                            "not a number",
                        )
                        .with_help("for booleans use `!` or `not`"),
                    );
                    return Lowered::Error;
                }
                Lowered::Val(self.op(Opcode::Neg, ty, &[v]))
            }
            ExprKind::Not(x) => match self.value_of(x, env, Type::Bool) {
                Some(v) => Lowered::Val(self.op(Opcode::Not, Type::Bool, &[v])),
                None => Lowered::Error,
            },
            ExprKind::Binary(op, a, b) => self.binary(*op, a, b, env),
            ExprKind::If(c, t, o) => self.value_if(e, c, t, o.as_deref(), env),
            ExprKind::Seq(_)
            | ExprKind::While { .. }
            | ExprKind::EachLight(_)
            | ExprKind::SampleLights { .. } => Lowered::Error,
        }
    }

    fn name(&mut self, n: &str, span: Span, env: &Env<'a>) -> Lowered<'a> {
        match env.get(n) {
            Some(Binding::Val(v)) => return Lowered::Val(*v),
            Some(Binding::Var(v)) => {
                let v = *v;
                return Lowered::Val(self.load(Storage::Var(v)));
            }
            Some(Binding::Str(s)) => return Lowered::Str(s.clone()),
            Some(Binding::Shader(c)) => return Lowered::Shader(c.clone()),
            Some(Binding::Error) => return Lowered::Error,
            None => {}
        }
        if self.is_field(n, span) {
            return Lowered::Val(self.load_field_at(n, span));
        }
        match n {
            "PI" => return Lowered::Val(self.cf(std::f32::consts::PI)),
            "TAU" => return Lowered::Val(self.cf(std::f32::consts::TAU)),
            _ => {}
        }
        if crate::lower::builtins::is_builtin(n) {
            self.error(
                Diagnostic::error(
                    span,
                    format!("`{n}` is a function, not a value"),
                    "used without arguments",
                )
                .with_help(format!("call it: `{n}(…)`")),
            );
            return Lowered::Error;
        }
        self.unknown_name(n, span, env, "name");
        Lowered::Error
    }

    /// Reports an unknown name with the closest known one as a hint.
    pub fn unknown_name(&mut self, n: &str, span: Span, env: &Env<'a>, what: &str) {
        let mut candidates: Vec<&str> = Vec::new();
        if what != "function or shader" {
            candidates.extend(env.keys().map(|s| s.as_str()));
            candidates.extend(poxel_vm::BUILTIN_FIELDS.iter().map(|f| f.name));
            candidates.extend(self.syms.field_names());
        }
        if what != "field or variable" {
            candidates.extend(self.syms.shader_names());
            candidates.extend(crate::lower::builtins::BUILTINS.iter().map(|b| b.name));
        }
        let mut d = Diagnostic::error(
            span,
            format!("unknown {what} `{n}`"),
            "not found in this scope",
        );
        if let Some(best) = closest(n, &candidates) {
            d = d.with_help(format!("did you mean `{best}`?"));
        }
        self.error(d);
    }

    fn call(
        &mut self,
        callee: &'a Ident,
        args: &'a [Arg],
        span: Span,
        env: &Env<'a>,
    ) -> Lowered<'a> {
        if let Some(b) = env.get(&callee.name) {
            let what = match b {
                Binding::Shader(_) => "a shader parameter",
                Binding::Str(_) => "a string",
                _ => "a value",
            };
            self.error(
                Diagnostic::error(
                    callee.span,
                    format!("`{}` cannot be called", callee.name),
                    format!("this is {what}"),
                )
                .with_help(if matches!(b, Binding::Shader(_)) {
                    format!("a shader parameter is run by naming it: `{}`", callee.name)
                } else {
                    "only shaders and built-in functions take arguments".to_string()
                }),
            );
            return Lowered::Error;
        }
        if callee.name == "sample_lights" {
            self.error(
                Diagnostic::error(
                    span,
                    "`sample_lights` takes a whole number and a shader",
                    "wrong arguments",
                )
                .with_help("write `sample_lights(4, lambert())`: the number of lights drawn per shading point, then the shader run for each"),
            );
            return Lowered::Error;
        }
        if callee.name == "each_light" {
            self.error(
                Diagnostic::error(
                    span,
                    "`each_light` takes exactly one shader",
                    "wrong arguments",
                )
                .with_help("write `each_light(lambert())`"),
            );
            return Lowered::Error;
        }
        if let Some(r) = self.builtin(callee, args, span, env) {
            return r;
        }
        self.unknown_name(&callee.name, callee.span, env, "function or shader");
        for a in args {
            let _ = self.expr(&a.value, env);
        }
        Lowered::Error
    }

    fn value_if(
        &mut self,
        e: &'a Expr,
        c: &'a Expr,
        t: &'a Expr,
        o: Option<&'a Expr>,
        env: &Env<'a>,
    ) -> Lowered<'a> {
        let Some(o) = o else {
            self.error(
                Diagnostic::error(e.span, "a value `if` needs an `else`", "no `else` branch")
                    .with_help("add `else …` with the value for lanes where the condition fails"),
            );
            return Lowered::Error;
        };
        let Some(cond) = self.value_of(c, env, Type::Bool) else {
            return Lowered::Error;
        };
        if self.mode == Mode::Lower {
            if let Some(b) = self.const_bool(cond) {
                return match self.any_value(if b { t } else { o }, env) {
                    Some(v) => Lowered::Val(v),
                    None => Lowered::Error,
                };
            }
        }
        let mut tv = None;
        let mut ov = None;
        let then = self.block(|s| tv = s.any_value(t, env));
        let otherwise = self.block(|s| ov = s.any_value(o, env));
        let (Some(tv), Some(ov)) = (tv, ov) else {
            return Lowered::Error;
        };
        let (tt, ot) = (self.f.ty(tv), self.f.ty(ov));
        let ty = match unify(tt, ot) {
            Some(t) => t,
            None => {
                self.error(
                    Diagnostic::error(
                        o.span,
                        format!("the branches of `if` differ: `{tt}` and `{ot}`"),
                        format!("this is a `{ot}`"),
                    )
                    .with_secondary(t.span, format!("this is a `{tt}`")),
                );
                return Lowered::Error;
            }
        };
        // Both branches store into one variable, zeroed first so it is defined on every path.
        let var = self.f.var("if_value", ty);
        let zeros = vec![0.0; ty.width()];
        let z = self.cconst(ty, &zeros);
        self.store_to(Storage::Var(var), z);
        let mut then = then;
        let mut otherwise = otherwise;
        self.blocks.push(std::mem::take(&mut then));
        let tv = self.coerce(tv, ty).unwrap_or(tv);
        self.store_to(Storage::Var(var), tv);
        then = self.blocks.pop().unwrap_or_default();
        self.blocks.push(std::mem::take(&mut otherwise));
        let ov = self.coerce(ov, ty).unwrap_or(ov);
        self.store_to(Storage::Var(var), ov);
        otherwise = self.blocks.pop().unwrap_or_default();
        self.push(IrStmt::If {
            cond,
            then,
            otherwise,
        });
        Lowered::Val(self.load(Storage::Var(var)))
    }

    fn binary(&mut self, op: BinOp, a: &'a Expr, b: &'a Expr, env: &Env<'a>) -> Lowered<'a> {
        match op {
            BinOp::And | BinOp::Or => {
                let x = self.value_of(a, env, Type::Bool);
                let y = self.value_of(b, env, Type::Bool);
                let (Some(x), Some(y)) = (x, y) else {
                    return Lowered::Error;
                };
                let o = if op == BinOp::And {
                    Opcode::And
                } else {
                    Opcode::Or
                };
                Lowered::Val(self.op(o, Type::Bool, &[x, y]))
            }
            BinOp::Eq | BinOp::Ne | BinOp::Lt | BinOp::Le | BinOp::Gt | BinOp::Ge => {
                let x = self.any_value(a, env);
                let y = self.any_value(b, env);
                let (Some(x), Some(y)) = (x, y) else {
                    return Lowered::Error;
                };
                let (tx, ty) = (self.f.ty(x), self.f.ty(y));
                if tx == Type::Bool && ty == Type::Bool && matches!(op, BinOp::Eq | BinOp::Ne) {
                    let d = self.op(Opcode::Xor, Type::Bool, &[x, y]);
                    return Lowered::Val(if op == BinOp::Eq {
                        self.op(Opcode::Not, Type::Bool, &[d])
                    } else {
                        d
                    });
                }
                for (t, e) in [(tx, a), (ty, b)] {
                    if !t.is_scalar() && t != Type::Error {
                        self.error(
                            Diagnostic::error(
                                e.span,
                                format!("`{}` compares numbers, found `{t}`", op.symbol()),
                                format!("this is a `{t}`"),
                            )
                            .with_help("compare components (`v.x`) or lengths (`length(v)`)"),
                        );
                        return Lowered::Error;
                    }
                }
                let o = match op {
                    BinOp::Eq => Opcode::Eq,
                    BinOp::Ne => Opcode::Ne,
                    BinOp::Lt => Opcode::Lt,
                    BinOp::Le => Opcode::Le,
                    BinOp::Gt => Opcode::Gt,
                    _ => Opcode::Ge,
                };
                Lowered::Val(self.op(o, Type::Bool, &[x, y]))
            }
            _ => {
                let x = self.any_value(a, env);
                let y = self.any_value(b, env);
                let (Some(x), Some(y)) = (x, y) else {
                    return Lowered::Error;
                };
                match self.arith(op, x, y, a.span.to(b.span)) {
                    Some(v) => Lowered::Val(v),
                    None => Lowered::Error,
                }
            }
        }
    }

    /// `x op y` for arithmetic operators, with scalar broadcast.
    pub fn arith(&mut self, op: BinOp, x: Value, y: Value, span: Span) -> Option<Value> {
        let (tx, ty) = (self.f.ty(x), self.f.ty(y));
        let Some(mut rt) = unify(tx, ty).filter(|t| t.is_numeric()) else {
            if tx != Type::Error && ty != Type::Error {
                let mut d = Diagnostic::error(
                    span,
                    format!("cannot apply `{}` to `{tx}` and `{ty}`", op.symbol()),
                    "mismatched operands",
                );
                if matches!(
                    (tx, ty),
                    (Type::Vec3, Type::Color) | (Type::Color, Type::Vec3)
                ) {
                    d = d.with_help("convert one side with `color(…)` or `vec3(…)`");
                } else if tx == Type::Bool || ty == Type::Bool {
                    d = d.with_help("turn a condition into a number with `float(…)`");
                }
                self.error(d);
            }
            return None;
        };
        if op == BinOp::Div && rt == Type::Int {
            rt = Type::Float;
        }
        let o = match op {
            BinOp::Add => Opcode::Add,
            BinOp::Sub => Opcode::Sub,
            BinOp::Mul => Opcode::Mul,
            BinOp::Div => Opcode::Div,
            _ => Opcode::Mod,
        };
        Some(self.op(o, rt, &[x, y]))
    }
}
