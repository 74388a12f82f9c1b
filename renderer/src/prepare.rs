//! From a scene and one program per material to a [`Renderer`]: resolve and load the textures
//! the programs name (once each), prepare the field layout of each material.

use crate::error::SceneError;
use crate::shade::Material;
use crate::texture::{strip_linear_prefix, Texture};
use crate::{Renderer, Scene};
use poxel_vm::VerifiedProgram;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Where a texture name from a program points: absolute names as they are, relative ones
/// against the scene's directory.
pub fn resolve_texture(scene_dir: &Path, name: &str) -> (PathBuf, bool) {
    let (name, linear) = strip_linear_prefix(name);
    let p = Path::new(name);
    let path = if p.is_absolute() {
        p.to_path_buf()
    } else {
        scene_dir.join(p)
    };
    (path, linear)
}

impl Renderer {
    /// A renderer for `scene` whose material `i` runs `programs[i]`. Textures named by the
    /// programs are loaded now; a missing or undecodable one is an error naming the file.
    pub fn from_programs(
        mut scene: Scene,
        programs: Vec<VerifiedProgram>,
    ) -> Result<Renderer, SceneError> {
        let mut textures: Vec<Texture> = Vec::new();
        let mut by_path: HashMap<(PathBuf, bool), usize> = HashMap::new();
        let mut materials = Vec::with_capacity(programs.len());
        for (spec, program) in scene.materials.iter().zip(programs) {
            let mut slots = Vec::new();
            for name in &program.program().textures {
                let key = resolve_texture(&scene.dir, name);
                let index = match by_path.get(&key) {
                    Some(&i) => i,
                    None => {
                        let t = Texture::load(&key.0, key.1, &mut scene.limits.memory)?;
                        textures.push(t);
                        by_path.insert(key, textures.len() - 1);
                        textures.len() - 1
                    }
                };
                slots.push(index);
            }
            materials.push(Material::new(
                spec.name.clone(),
                program,
                spec.fields.clone(),
                slots,
            ));
        }
        Renderer::new(scene, materials, textures)
    }
}
