//! The names a session defines (shaders, user fields, materials), kept as one table that grows
//! with every unit added, so a lookup or a check of a new unit never walks the earlier units.

use crate::ast::{Expr, Item, ShaderDecl};
use crate::diag::Span;
use crate::types::Type;
use std::collections::HashMap;
use std::sync::Arc;

/// One parsed and checked file.
#[derive(Debug, Clone)]
pub(crate) struct Unit {
    pub(crate) name: String,
    pub(crate) items: Vec<Item>,
    pub(crate) std: bool,
}

/// Where a definition is: item `item` of unit `unit`.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub(crate) struct ItemRef {
    pub(crate) unit: u32,
    pub(crate) item: u32,
}

/// The first definition of every name, by kind.
#[derive(Clone, Debug, Default)]
pub(crate) struct SymbolTable {
    shaders: HashMap<String, ItemRef>,
    fields: HashMap<String, ItemRef>,
    materials: HashMap<String, ItemRef>,
}

/// The kind of a definition (each kind has its own names).
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub(crate) enum Kind {
    Shader,
    Field,
    Material,
}

impl SymbolTable {
    fn map(&self, kind: Kind) -> &HashMap<String, ItemRef> {
        match kind {
            Kind::Shader => &self.shaders,
            Kind::Field => &self.fields,
            Kind::Material => &self.materials,
        }
    }

    fn map_mut(&mut self, kind: Kind) -> &mut HashMap<String, ItemRef> {
        match kind {
            Kind::Shader => &mut self.shaders,
            Kind::Field => &mut self.fields,
            Kind::Material => &mut self.materials,
        }
    }

    /// The definition of `name` of `kind`, if any.
    pub(crate) fn get(&self, kind: Kind, name: &str) -> Option<ItemRef> {
        self.map(kind).get(name).copied()
    }

    /// Records `at` as the definition of `name` unless one exists (the first one stays).
    pub(crate) fn define(&mut self, kind: Kind, name: &str, at: ItemRef) {
        let map = self.map_mut(kind);
        if !map.contains_key(name) {
            map.insert(name.to_string(), at);
        }
    }

    /// Forgets every definition made by units `mark..` (`units` still holds them).
    pub(crate) fn forget_units(&mut self, mark: usize, units: &[Arc<Unit>]) {
        for u in units.iter().skip(mark) {
            for item in &u.items {
                if let Some((kind, name)) = definition(item) {
                    let map = self.map_mut(kind);
                    if map.get(name).is_some_and(|r| r.unit as usize >= mark) {
                        map.remove(name);
                    }
                }
            }
        }
    }
}

/// The kind and name an item defines (`None` for an import).
pub(crate) fn definition(item: &Item) -> Option<(Kind, &str)> {
    match item {
        Item::Shader(d) => Some((Kind::Shader, d.name.name.as_str())),
        Item::Field { name, .. } => Some((Kind::Field, name.name.as_str())),
        Item::Material { name, .. } => Some((Kind::Material, name.name.as_str())),
        Item::Import { .. } => None,
    }
}

/// Everything visible by name while checking or lowering: a view of a session's units
/// through its symbol table.
#[derive(Copy, Clone)]
pub struct Symbols<'a> {
    units: &'a [Arc<Unit>],
    table: &'a SymbolTable,
}

impl<'a> Symbols<'a> {
    pub(crate) fn new(units: &'a [Arc<Unit>], table: &'a SymbolTable) -> Symbols<'a> {
        Symbols { units, table }
    }

    fn item(&self, kind: Kind, name: &str) -> Option<&'a Item> {
        let at = self.table.get(kind, name)?;
        self.units
            .get(at.unit as usize)?
            .items
            .get(at.item as usize)
    }

    /// The shader declaration named `name`.
    pub fn shader(&self, name: &str) -> Option<&'a ShaderDecl> {
        match self.item(Kind::Shader, name)? {
            Item::Shader(d) => Some(d),
            _ => None,
        }
    }

    /// True if a shader named `name` is defined.
    pub fn has_shader(&self, name: &str) -> bool {
        self.table.get(Kind::Shader, name).is_some()
    }

    /// The user field named `name`: its type, default and the span of its name (`None` also
    /// for a field whose declared type is not a type).
    pub fn field(&self, name: &str) -> Option<(Type, &'a Expr, Span)> {
        match self.item(Kind::Field, name)? {
            Item::Field { name, ty, default } => {
                Type::from_name(&ty.name.name).map(|t| (t, default, name.span))
            }
            _ => None,
        }
    }

    /// True if a user field named `name` is defined.
    pub fn has_field(&self, name: &str) -> bool {
        self.field(name).is_some()
    }

    /// The body of the material named `name`.
    pub fn material(&self, name: &str) -> Option<&'a Expr> {
        match self.item(Kind::Material, name)? {
            Item::Material { body, .. } => Some(body),
            _ => None,
        }
    }

    /// The names of every shader (in no particular order).
    pub fn shader_names(&self) -> impl Iterator<Item = &'a str> {
        self.table.shaders.keys().map(String::as_str)
    }

    /// The names of every user field (in no particular order).
    pub fn field_names(&self) -> impl Iterator<Item = &'a str> {
        self.table.fields.keys().map(String::as_str)
    }

    /// The names of every material (in no particular order).
    pub fn material_names(&self) -> impl Iterator<Item = &'a str> {
        self.table.materials.keys().map(String::as_str)
    }
}
