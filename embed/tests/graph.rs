//! Graphs built in Rust nesting deeper than the printer and the parser can recurse are
//! refused before either runs, with a clear error, never a stack overflow.

use poxel_embed::builder::{call, field, if_then, Graph, E};
use poxel_embed::{EmbedError, Level, Request, Session, MAX_GRAPH_DEPTH};

/// `if backface then (if backface then … lambert())`, `depth` levels deep (a sequence
/// `lambert() >> lambert() >> …` is flat, one level however long).
fn chain(depth: usize) -> E {
    let mut e = call("lambert", []);
    for _ in 1..depth {
        e = if_then(field("backface"), e, None);
    }
    e
}

fn graph(depth: usize) -> Graph {
    let mut g = Graph::new();
    g.material("deep", chain(depth));
    g
}

/// Drops `g` on a thread with a large stack: dropping a 100,000-deep expression recurses
/// once per level too (the embedder's drop, not the library's).
fn drop_deep(g: Graph) {
    std::thread::Builder::new()
        .stack_size(256 << 20)
        .spawn(move || drop(g))
        .expect("a thread")
        .join()
        .expect("the drop");
}

#[test]
fn a_graph_100000_deep_is_refused_before_it_is_printed() {
    for depth in [100_000, 10_000, MAX_GRAPH_DEPTH + 1] {
        let mut s = Session::new();
        let g = graph(depth);
        let e = s.add_graph("deep.pxl", &g).unwrap_err();
        let EmbedError::Source(text) = &e else {
            panic!("{e:?}")
        };
        assert!(
            text.contains("graph `deep.pxl`: material `deep` nests deeper than 1000 levels"),
            "{text}"
        );
        assert!(!s.materials().contains(&"deep".to_string()));
        drop_deep(g);
    }
}

#[test]
fn graphs_within_the_depth_are_the_parsers_to_judge() {
    // 1000 levels print; the parser refuses them in its own words.
    let mut s = Session::new();
    let e = s
        .add_graph("deep.pxl", &graph(MAX_GRAPH_DEPTH))
        .unwrap_err();
    assert!(
        matches!(&e, EmbedError::Source(t) if t.contains("nesting too deep")),
        "{e:?}"
    );
    // 100 levels are a graph like any other.
    s.add_graph("chain.pxl", &graph(100)).unwrap();
    let shader = s.compile("deep", &Request::new(Level::O2)).unwrap();
    assert!(shader.field("C").unwrap().written);
}
