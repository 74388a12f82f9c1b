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
    /// The source file its spans point into (a scene file for a material expression taken
    /// from it).
    pub(crate) file: u32,
}

/// Where a definition is: item `item` of unit `unit`.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub(crate) struct ItemRef {
    pub(crate) unit: u32,
    pub(crate) item: u32,
}

/// The definitions of every name, by kind, in unit order: one, or a std definition and the
/// user definition that shadows it. A name resolves where it is written: in unit `u`, to the
/// last definition made by unit `u` or an earlier one, so the standard library always sees its
/// own definitions and a user's shadowing one is seen by its unit and the units after it.
#[derive(Clone, Debug, Default)]
pub(crate) struct SymbolTable {
    shaders: HashMap<String, Defs>,
    fields: HashMap<String, Defs>,
    materials: HashMap<String, Defs>,
    /// The unit whose names a span of each file resolves in (the latest unit of the file).
    file_units: HashMap<u32, u32>,
}

/// The definitions of one name, in unit order (rarely more than one).
type Defs = smallvec::SmallVec<[ItemRef; 1]>;

/// The kind of a definition (each kind has its own names).
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub(crate) enum Kind {
    Shader,
    Field,
    Material,
}

impl SymbolTable {
    fn map(&self, kind: Kind) -> &HashMap<String, Defs> {
        match kind {
            Kind::Shader => &self.shaders,
            Kind::Field => &self.fields,
            Kind::Material => &self.materials,
        }
    }

    fn map_mut(&mut self, kind: Kind) -> &mut HashMap<String, Defs> {
        match kind {
            Kind::Shader => &mut self.shaders,
            Kind::Field => &mut self.fields,
            Kind::Material => &mut self.materials,
        }
    }

    /// The definition of `name` of `kind` seen from unit `scope` (the last one made by a unit
    /// up to `scope`), if any.
    pub(crate) fn get(&self, kind: Kind, name: &str, scope: u32) -> Option<ItemRef> {
        self.map(kind)
            .get(name)?
            .iter()
            .rev()
            .find(|r| r.unit <= scope)
            .copied()
    }

    /// The unit a name written at `at` resolves in: the latest unit of its file, or every
    /// unit for a span of no unit's file ([`Span::NOWHERE`], a name asked for by API).
    pub(crate) fn scope_of(&self, at: Span) -> u32 {
        self.file_units.get(&at.file).copied().unwrap_or(u32::MAX)
    }

    /// Records that unit `unit` has its spans in file `file`.
    pub(crate) fn enter_unit(&mut self, unit: u32, file: u32) {
        self.file_units.insert(file, unit);
    }

    /// Records `at` as a definition of `name`, after the earlier ones.
    pub(crate) fn define(&mut self, kind: Kind, name: &str, at: ItemRef) {
        let defs = self.map_mut(kind).entry(name.to_string()).or_default();
        if !defs.contains(&at) {
            defs.push(at);
        }
    }

    /// Forgets every definition made by units `mark..` (`units` still holds them).
    pub(crate) fn forget_units(&mut self, mark: usize, units: &[Arc<Unit>]) {
        for u in units.iter().skip(mark) {
            for item in &u.items {
                if let Some((kind, name)) = definition(item) {
                    let map = self.map_mut(kind);
                    if let Some(defs) = map.get_mut(name) {
                        defs.retain(|r| (r.unit as usize) < mark);
                        if defs.is_empty() {
                            map.remove(name);
                        }
                    }
                }
            }
        }
        // A file of a forgotten unit resolves in its latest remaining unit, if any.
        self.file_units.retain(|_, u| (*u as usize) < mark);
        for (i, u) in units.iter().enumerate().take(mark) {
            if units[mark..].iter().any(|f| f.file == u.file) {
                self.file_units.insert(u.file, i as u32);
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

    fn item(&self, kind: Kind, name: &str, at: Span) -> Option<&'a Item> {
        let at = self.table.get(kind, name, self.table.scope_of(at))?;
        self.units
            .get(at.unit as usize)?
            .items
            .get(at.item as usize)
    }

    /// The shader declaration the name `name` written at `at` denotes ([`Span::NOWHERE`]:
    /// the latest definition, a user's shadowing a std one).
    pub fn shader(&self, name: &str, at: Span) -> Option<&'a ShaderDecl> {
        match self.item(Kind::Shader, name, at)? {
            Item::Shader(d) => Some(d),
            _ => None,
        }
    }

    /// True if the name `name` written at `at` denotes a shader.
    pub fn has_shader(&self, name: &str, at: Span) -> bool {
        self.shader(name, at).is_some()
    }

    /// The user field the name `name` written at `at` denotes: its type, default and the
    /// span of its name, which tells a shadowing field from the std one (`None` also for a
    /// field whose declared type is not a type).
    pub fn field(&self, name: &str, at: Span) -> Option<(Type, &'a Expr, Span)> {
        match self.item(Kind::Field, name, at)? {
            Item::Field { name, ty, default } => {
                Type::from_name(&ty.name.name).map(|t| (t, default, name.span))
            }
            _ => None,
        }
    }

    /// The type and default of the user field whose name is at `def` (the span
    /// [`Symbols::field`] gives).
    pub fn field_defined_at(&self, def: Span) -> Option<(Type, &'a Expr)> {
        let unit = self.units.get(self.table.scope_of(def) as usize)?;
        unit.items.iter().find_map(|i| match i {
            Item::Field { name, ty, default } if name.span == def => {
                Type::from_name(&ty.name.name).map(|t| (t, default))
            }
            _ => None,
        })
    }

    /// True if the name `name` written at `at` denotes a user field.
    pub fn has_field(&self, name: &str, at: Span) -> bool {
        self.field(name, at).is_some()
    }

    /// The body of the material named `name`.
    pub fn material(&self, name: &str) -> Option<&'a Expr> {
        match self.item(Kind::Material, name, Span::NOWHERE)? {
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
