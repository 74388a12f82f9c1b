//! Graphs from the [`builder`](crate::builder), measured before anything recurses over them:
//! adding a graph prints it as source and parses that, and the printer and the parser
//! recurse once per level of nesting, so a graph built deep enough (100,000 levels) would
//! overflow the stack. The measure is a loop with its own stack, not a recursion.

use poxel_compiler::ast::{Expr, ExprKind, Item, ShaderBody, Stmt};
use poxel_compiler::builder::Graph;

/// The deepest nesting [`Session::add_graph`](crate::Session::add_graph) takes: expressions
/// within expressions, and statement blocks within blocks. Far above what the parser accepts
/// (200 levels of parentheses, which a deeper graph meets when printed), far below what
/// overflows a thread's stack while printing.
pub const MAX_GRAPH_DEPTH: usize = 1000;

/// What the walk still has to look at.
enum Node<'a> {
    Expr(&'a Expr),
    Stmts(&'a [Stmt]),
}

/// The first item of `graph` nesting deeper than [`MAX_GRAPH_DEPTH`], named as diagnostics
/// name it (`material \`m\``), if any.
pub(crate) fn too_deep(graph: &Graph) -> Option<String> {
    graph.items.iter().find_map(|item| {
        let (what, roots) = roots(item);
        roots
            .into_iter()
            .any(|root| deeper_than(root, MAX_GRAPH_DEPTH))
            .then_some(what)
    })
}

/// An item's name and the nodes at its top.
fn roots(item: &Item) -> (String, Vec<Node<'_>>) {
    match item {
        Item::Import { path, .. } => (format!("import `{path}`"), Vec::new()),
        Item::Field { name, default, .. } => {
            (format!("field `{}`", name.name), vec![Node::Expr(default)])
        }
        Item::Material { name, body } => {
            (format!("material `{}`", name.name), vec![Node::Expr(body)])
        }
        Item::Shader(d) => {
            let mut roots: Vec<Node> = d
                .params
                .iter()
                .filter_map(|p| p.default.as_ref().map(Node::Expr))
                .collect();
            roots.push(match &d.body {
                ShaderBody::Composite(e) => Node::Expr(e),
                ShaderBody::Block(stmts) => Node::Stmts(stmts),
            });
            (format!("shader `{}`", d.name.name), roots)
        }
    }
}

/// True if `root` nests deeper than `max` levels (the root is level 1). Stops at the first
/// node past `max`, so a deep chain costs no more than `max` steps down it.
fn deeper_than<'a>(root: Node<'a>, max: usize) -> bool {
    let mut todo = vec![(root, 1)];
    while let Some((node, depth)) = todo.pop() {
        if depth > max {
            return true;
        }
        let below = depth + 1;
        match node {
            Node::Stmts(stmts) => {
                for s in stmts {
                    match s {
                        Stmt::Let { value, .. }
                        | Stmt::Assign { value, .. }
                        | Stmt::Expr(value) => todo.push((Node::Expr(value), below)),
                        Stmt::If {
                            cond,
                            then,
                            otherwise,
                            ..
                        } => {
                            todo.push((Node::Expr(cond), below));
                            todo.push((Node::Stmts(then), below));
                            todo.push((Node::Stmts(otherwise), below));
                        }
                    }
                }
            }
            Node::Expr(e) => {
                let mut push = |e: &'a Expr| todo.push((Node::Expr(e), below));
                match &e.kind {
                    ExprKind::Int(_)
                    | ExprKind::Float(_)
                    | ExprKind::Bool(_)
                    | ExprKind::Str(_)
                    | ExprKind::Name(_) => {}
                    ExprKind::Call { args, .. } => args.iter().for_each(|a| push(&a.value)),
                    ExprKind::Seq(parts) => parts.iter().for_each(push),
                    ExprKind::Swizzle(x, _) | ExprKind::Neg(x) | ExprKind::Not(x) => push(x),
                    ExprKind::EachLight(x) | ExprKind::SampleLights { body: x, .. } => push(x),
                    ExprKind::Binary(_, a, b)
                    | ExprKind::While {
                        cond: a, body: b, ..
                    } => {
                        push(a);
                        push(b);
                    }
                    ExprKind::If(c, t, o) => {
                        push(c);
                        push(t);
                        if let Some(o) = o {
                            push(o);
                        }
                    }
                }
            }
        }
    }
    false
}

#[cfg(test)]
mod tests {
    use super::*;
    use poxel_compiler::builder::{field, ShaderBuilder};

    /// A shader whose body is `depth` blocks of `if` nested in one another.
    fn nested_ifs(depth: usize) -> Graph {
        let mut body = vec![Stmt::Expr(field("C").0)];
        for _ in 1..depth {
            body = vec![Stmt::If {
                cond: field("backface").0,
                then: body,
                otherwise: Vec::new(),
                span: Default::default(),
            }];
        }
        let mut shader = ShaderBuilder::new("deep");
        for s in body {
            shader = shader.stmt(s);
        }
        let mut g = Graph::new();
        g.shader(shader);
        g
    }

    #[test]
    fn statement_blocks_count_as_levels() {
        assert_eq!(too_deep(&nested_ifs(MAX_GRAPH_DEPTH / 2)), None);
        assert_eq!(
            too_deep(&nested_ifs(MAX_GRAPH_DEPTH)).as_deref(),
            Some("shader `deep`")
        );
    }
}
