//! [`Builder`]: a scene while it is being assembled, with the checks every section's values
//! go through (finite, within the coordinate limit, a known material) and the memory of its
//! triangles reserved before they are made.

use super::{check_number, MaterialSpec, MaterialxDocument, MAX_COORDINATE};
use crate::budget::Limits;
use crate::error::SceneError;
use crate::geometry::{Geometry, Triangle, TRIANGLE_BYTES};
use crate::lights::SphereObject;
use crate::units::{Count, Size};
use glam::Vec3;
use poxel_compiler::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// State while a scene is being assembled.
pub(super) struct Builder {
    pub(super) path: PathBuf,
    pub(super) dir: PathBuf,
    pub(super) materials: Vec<MaterialSpec>,
    pub(super) by_name: BTreeMap<String, u32>,
    pub(super) triangles: Vec<Triangle>,
    /// The sphere objects, whose triangles mesh lights sample as spheres.
    pub(super) spheres: Vec<SphereObject>,
    pub(super) warnings: Vec<String>,
    pub(super) inputs: Vec<PathBuf>,
    /// The MaterialX documents imported so far (each once, however many materials use it).
    pub(super) materialx: Vec<MaterialxDocument>,
    pub(super) limits: Limits,
}

impl Builder {
    /// Holds the memory of `count` more triangles for `what`, after checking that they fit
    /// with the working memory of the BVH all the scene's triangles will need (so a scene
    /// too large to render is refused before its triangles are made).
    pub(super) fn reserve_triangles(&mut self, what: &str, count: u64) -> Result<(), SceneError> {
        let path = self.path.clone();
        self.reserve_triangles_of(&path, what, count)
    }

    /// [`Builder::reserve_triangles`] for triangles from the file `path`.
    pub(super) fn reserve_triangles_of(
        &mut self,
        path: &Path,
        what: &str,
        count: u64,
    ) -> Result<(), SceneError> {
        let total = self.triangles.len() as u64 + count;
        let bytes = count.saturating_mul(TRIANGLE_BYTES);
        let bvh = Geometry::build_bytes(total);
        let description = format!("{what}: {} triangles", Count(count));
        self.limits.memory.check(
            path,
            &format!(
                "{description} ({}), then the BVH of all {} triangles ({})",
                Size(bytes),
                Count(total),
                Size(bvh)
            ),
            bytes.saturating_add(bvh),
        )?;
        self.limits.memory.hold(path, &description, bytes)?;
        self.triangles
            .reserve(usize::try_from(count).unwrap_or(usize::MAX));
        Ok(())
    }

    pub(super) fn invalid(
        &self,
        field: impl Into<String>,
        message: impl Into<String>,
    ) -> SceneError {
        SceneError::invalid(&self.path, field, message)
    }

    pub(super) fn finite<const N: usize>(
        &self,
        field: &str,
        v: [f32; N],
    ) -> Result<[f32; N], SceneError> {
        for x in v {
            check_number(x).map_err(|m| self.invalid(field, m))?;
        }
        Ok(v)
    }

    pub(super) fn vec3(&self, field: &str, v: [f32; 3]) -> Result<Vec3, SceneError> {
        self.finite(field, v).map(Vec3::from)
    }

    pub(super) fn colour(&self, field: &str, v: [f32; 3]) -> Result<Vec3, SceneError> {
        let c = self.vec3(field, v)?;
        if c.min_element() < 0.0 {
            return Err(self.invalid(field, "colours and intensities must not be negative"));
        }
        Ok(c)
    }

    pub(super) fn direction(&self, field: &str, v: [f32; 3]) -> Result<Vec3, SceneError> {
        let d = self.vec3(field, v)?;
        let n = d.normalize_or_zero();
        if n == Vec3::ZERO || !n.is_finite() {
            return Err(self.invalid(field, "a direction must not be the zero vector"));
        }
        Ok(n)
    }

    pub(super) fn param(&self, field: &str, v: &toml::Value) -> Result<Value, SceneError> {
        let num = |x: &toml::Value| -> Option<f32> {
            match x {
                toml::Value::Float(f) => Some(*f as f32),
                toml::Value::Integer(i) => Some(*i as f32),
                _ => None,
            }
        };
        let value = match v {
            toml::Value::Float(f) => Value::Float(self.finite(field, [*f as f32])?[0]),
            toml::Value::Integer(i) => {
                Value::Int(i32::try_from(*i).map_err(|_| {
                    self.invalid(field, format!("{i} does not fit a 32-bit integer"))
                })?)
            }
            toml::Value::Boolean(b) => Value::Bool(*b),
            toml::Value::String(s) => Value::Str(s.clone()),
            toml::Value::Array(a) if a.len() == 2 || a.len() == 3 => {
                let xs: Option<Vec<f32>> = a.iter().map(num).collect();
                let xs = xs.ok_or_else(|| self.invalid(field, "array elements must be numbers"))?;
                if xs.len() == 2 {
                    Value::Vec2(self.finite(field, [xs[0], xs[1]])?)
                } else {
                    Value::Vec3(self.finite(field, [xs[0], xs[1], xs[2]])?)
                }
            }
            _ => {
                return Err(self.invalid(
                    field,
                    "expected a number, boolean, string or an array of 2 or 3 numbers",
                ))
            }
        };
        Ok(value)
    }

    pub(super) fn push_material(&mut self, spec: MaterialSpec) -> u32 {
        let id = self.materials.len() as u32;
        self.by_name.insert(spec.name.clone(), id);
        self.materials.push(spec);
        id
    }

    pub(super) fn material_id(&self, field: &str, name: &str) -> Result<u32, SceneError> {
        self.by_name.get(name).copied().ok_or_else(|| {
            let known: Vec<&str> = self
                .by_name
                .keys()
                .filter(|k| !k.contains(':'))
                .map(String::as_str)
                .collect();
            self.invalid(
                field,
                format!(
                    "no material named `{name}` (the scene defines: {})",
                    if known.is_empty() {
                        "none".to_string()
                    } else {
                        known.join(", ")
                    }
                ),
            )
        })
    }

    /// Checks the triangles from `first` on, which `field` made, whole: a centre and a radius,
    /// a corner and its edges, or a box and its transform may each be in range while the
    /// surface is not.
    pub(super) fn check_reach(&self, field: &str, first: usize) -> Result<(), SceneError> {
        match self.triangles[first..]
            .iter()
            .flat_map(|t| t.p)
            .find(|&p| !within_limit(p))
        {
            Some(p) => Err(self.invalid(
                field,
                format!("reaches {p}, beyond the coordinate limit (magnitude {MAX_COORDINATE:e})"),
            )),
            None => Ok(()),
        }
    }
}

/// True if `p` is finite and within the coordinate limit ([`MAX_COORDINATE`]).
pub(super) fn within_limit(p: Vec3) -> bool {
    p.is_finite() && p.abs().max_element() <= MAX_COORDINATE
}
