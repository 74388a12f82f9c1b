//! The shaders a session keeps are bounded: however many distinct requests come, at most its
//! cache capacity stay, the least recently used dropped first; `clear_cache` drops them all.
//! Counted in cache entries (what holds the memory), not in RSS.

use poxel_embed::testing::TestHost;
use poxel_embed::{Level, Request, Session, Shader, Value, Vm, DEFAULT_CACHE_CAPACITY};

fn session() -> Session {
    let mut s = Session::new();
    s.add_source(
        "cache.pxl",
        "material plastic = checker(4.0) >> shadowed(lambert());\n",
    )
    .unwrap();
    s
}

/// A generic request of its own for each `i` (the checker's scale).
fn request(i: usize) -> Request {
    Request::new(Level::O2)
        .generic(true)
        .param("scale", Value::Float(i as f32))
}

/// True if `a` and `b` are one shader (a packet of one runs on the other), not two compiles.
fn same(a: &Shader, b: &Shader) -> bool {
    let mut packet = b.packet(8).unwrap();
    a.run(&mut Vm::new(), &mut packet, &mut TestHost::default())
        .is_ok()
}

#[test]
fn distinct_requests_keep_at_most_the_capacity() {
    let mut s = session();
    assert_eq!(s.cache_capacity(), DEFAULT_CACHE_CAPACITY);
    for i in 0..3 * DEFAULT_CACHE_CAPACITY {
        s.compile("plastic", &request(i)).unwrap();
        assert!(s.cached_shaders() <= DEFAULT_CACHE_CAPACITY, "{i}");
    }
    assert_eq!(s.cached_shaders(), DEFAULT_CACHE_CAPACITY);
    s.clear_cache();
    assert_eq!(s.cached_shaders(), 0);
    // Compiling still works, and fills the cache again.
    s.compile("plastic", &request(1)).unwrap();
    assert!(s.cached_shaders() > 0);
}

#[test]
fn the_least_recently_used_is_dropped_first() {
    let mut s = session();
    s.set_cache_capacity(3);
    let specialized = |i: usize| Request::new(Level::O2).param("scale", Value::Float(i as f32));
    let a = s.compile("plastic", &specialized(1)).unwrap();
    let b = s.compile("plastic", &specialized(2)).unwrap();
    let c = s.compile("plastic", &specialized(3)).unwrap();
    assert!(same(&a, &s.compile("plastic", &specialized(1)).unwrap()));
    s.compile("plastic", &specialized(4)).unwrap();
    assert_eq!(s.cached_shaders(), 3);
    // b was the least recently used: compiled again, a new shader; a and c stay.
    assert!(same(&a, &s.compile("plastic", &specialized(1)).unwrap()));
    assert!(same(&c, &s.compile("plastic", &specialized(3)).unwrap()));
    let b_again = s.compile("plastic", &specialized(2)).unwrap();
    assert!(!same(&b, &b_again));
    assert_eq!(b.program().program(), b_again.program().program());
}

#[test]
fn a_smaller_capacity_drops_at_once_and_zero_keeps_nothing() {
    let mut s = session();
    for i in 0..10 {
        s.compile("plastic", &request(i)).unwrap();
    }
    assert!(s.cached_shaders() >= 10);
    s.set_cache_capacity(4);
    assert_eq!(s.cached_shaders(), 4);
    s.set_cache_capacity(0);
    assert_eq!(s.cached_shaders(), 0);
    let a = s.compile("plastic", &request(1)).unwrap();
    let again = s.compile("plastic", &request(1)).unwrap();
    assert_eq!(s.cached_shaders(), 0);
    assert!(!same(&a, &again));
    assert_eq!(a.program().program(), again.program().program());
}
