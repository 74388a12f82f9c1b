//! The shaders a session keeps by specialization key, so that asking again compiles nothing:
//! at most a capacity of them, the least recently used dropped first. Without a bound, every
//! distinct request (a generic program given new values, say) kept its program for the
//! session's life: 20,000 of them held some 379 MB through the C API.

use crate::Shader;
use poxel_optimizer::cache::SpecializationKey;
use std::collections::HashMap;

/// How many shaders a new [`Session`](crate::Session) keeps (each a verified program,
/// typically 2 to 100 KB).
pub const DEFAULT_CACHE_CAPACITY: usize = 256;

/// Shaders by key, each with the tick of its last use.
pub(crate) struct ShaderCache {
    entries: HashMap<SpecializationKey, (Shader, u64)>,
    capacity: usize,
    tick: u64,
}

impl ShaderCache {
    pub(crate) fn new() -> ShaderCache {
        ShaderCache {
            entries: HashMap::new(),
            capacity: DEFAULT_CACHE_CAPACITY,
            tick: 0,
        }
    }

    fn next_tick(&mut self) -> u64 {
        self.tick += 1;
        self.tick
    }

    /// The shader of `key`, now the most recently used.
    pub(crate) fn get(&mut self, key: &SpecializationKey) -> Option<Shader> {
        let tick = self.next_tick();
        let (shader, used) = self.entries.get_mut(key)?;
        *used = tick;
        Some(shader.clone())
    }

    /// Keeps `shader` under `key` (replacing an entry of the key unless `keep_old`), then
    /// drops the least recently used entries beyond the capacity.
    pub(crate) fn insert(&mut self, key: SpecializationKey, shader: &Shader, keep_old: bool) {
        let tick = self.next_tick();
        if !(keep_old && self.entries.contains_key(&key)) {
            self.entries.insert(key, (shader.clone(), tick));
        }
        self.shrink();
    }

    /// Drops the least recently used entries until at most `capacity` are left. One scan per
    /// entry dropped: a few hundred comparisons against a compile of milliseconds.
    fn shrink(&mut self) {
        while self.entries.len() > self.capacity {
            let oldest = self
                .entries
                .iter()
                .min_by_key(|(_, (_, used))| *used)
                .map(|(k, _)| k.clone());
            match oldest {
                Some(k) => self.entries.remove(&k),
                None => break,
            };
        }
    }

    pub(crate) fn set_capacity(&mut self, capacity: usize) {
        self.capacity = capacity;
        self.shrink();
    }

    pub(crate) fn capacity(&self) -> usize {
        self.capacity
    }

    pub(crate) fn len(&self) -> usize {
        self.entries.len()
    }

    /// Drops every entry and the table's memory with them.
    pub(crate) fn clear(&mut self) {
        self.entries = HashMap::new();
    }
}
