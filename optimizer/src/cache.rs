//! The specialization cache: compiled programs keyed by what they were specialized on.

use crate::{compile, Compiled, Facts, Level, Options};
use poxel_compiler::{Diagnostics, Session, Value};
use std::collections::HashMap;
use std::sync::Arc;

/// What a specialized program depends on: the material, its scene overrides, the scene
/// facts, the level and the chosen passes. Override values are keyed by their exact text
/// (`Debug` of `f32` keeps −0 and every digit needed to round-trip).
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct SpecializationKey {
    /// The material.
    pub material: String,
    /// The overrides, as `name=value` text, in the order given.
    pub overrides: Vec<String>,
    /// The scene facts.
    pub facts: Facts,
    /// The level.
    pub level: Level,
    /// The explicit pass list, the disabled passes and the budget's bits.
    pub passes: (Option<Vec<String>>, Vec<String>, u32),
}

impl SpecializationKey {
    /// The key of one compilation.
    pub fn new(material: &str, overrides: &[(String, Value)], options: &Options) -> Self {
        SpecializationKey {
            material: material.to_string(),
            overrides: overrides
                .iter()
                .map(|(n, v)| format!("{n}={v:?}"))
                .collect(),
            facts: options.facts.clone(),
            level: options.level,
            passes: (
                options.passes.clone(),
                options.disable.clone(),
                options.error_budget.to_bits(),
            ),
        }
    }
}

/// Compiled programs of one [`Session`], by [`SpecializationKey`]. A renderer keeps one per
/// scene and asks it for every (material, overrides, facts) it meets.
#[derive(Default)]
pub struct SpecializationCache {
    programs: HashMap<SpecializationKey, Arc<Compiled>>,
    hits: usize,
    misses: usize,
}

impl SpecializationCache {
    /// An empty cache.
    pub fn new() -> Self {
        Self::default()
    }

    /// The program for this key, compiled with [`compile`] the first time it is asked for.
    pub fn get_or_compile(
        &mut self,
        session: &Session,
        material: &str,
        overrides: &[(String, Value)],
        options: &Options,
    ) -> Result<Arc<Compiled>, Diagnostics> {
        let key = SpecializationKey::new(material, overrides, options);
        if let Some(c) = self.programs.get(&key) {
            self.hits += 1;
            return Ok(c.clone());
        }
        self.misses += 1;
        let c = Arc::new(compile(session, material, overrides, options)?);
        self.programs.insert(key, c.clone());
        Ok(c)
    }

    /// The number of programs held.
    pub fn len(&self) -> usize {
        self.programs.len()
    }
    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.programs.is_empty()
    }
    /// Lookups answered from the cache.
    pub fn hits(&self) -> usize {
        self.hits
    }
    /// Lookups that compiled.
    pub fn misses(&self) -> usize {
        self.misses
    }
}
