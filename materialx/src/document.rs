//! MaterialX documents as plain data: every element of a file and of the files it includes
//! (`xi:include`) in one arena, each with its place (file, line, column), its attributes and
//! its children.
//!
//! An included file's root stays in the tree as a *scope* (its `colorspace` and `fileprefix`
//! apply to what it holds) but its children are the including element's children for name
//! lookup, as MaterialX merges an include into the document.

use crate::error::{ImportError, Place};
use std::path::{Path, PathBuf};

/// Handle of an element in a [`Document`].
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash)]
pub struct ElementId(u32);

/// Handle of a source file in a [`Document`].
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash)]
pub struct FileId(u32);

/// One XML element.
#[derive(Clone, Debug)]
pub struct Element {
    /// The tag: a node's category (`multiply`), or `nodegraph`, `nodedef`, `input`, …
    pub category: String,
    /// The `name` attribute (empty when there is none).
    pub name: String,
    /// Every other attribute, in document order.
    pub attributes: Vec<(String, String)>,
    /// Child elements, in document order (an include's elements in its place).
    pub children: Vec<ElementId>,
    /// The enclosing element (an included file's root for that file's top level).
    pub parent: Option<ElementId>,
    /// Where the element starts.
    pub file: FileId,
    /// Line of the element's start (1-based).
    pub line: u32,
    /// Column of the element's start (1-based).
    pub column: u32,
    /// True for the root of an included file: a scope for inherited attributes, not a node.
    pub is_include_root: bool,
}

impl Element {
    /// The attribute `key`, if present.
    pub fn attr(&self, key: &str) -> Option<&str> {
        self.attributes
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }
}

/// The most files one document may include, directly or not (a guard against include bombs).
pub const MAX_FILES: usize = 256;
/// The most elements one document (with its includes) may hold.
pub const MAX_ELEMENTS: usize = 1 << 20;
/// The largest file read.
pub const MAX_FILE_BYTES: u64 = 64 << 20;

/// A document and everything it includes.
#[derive(Clone, Debug, Default)]
pub struct Document {
    elements: Vec<Element>,
    files: Vec<PathBuf>,
}

impl Document {
    /// Reads `path` and the files it includes.
    pub fn load(path: &Path) -> Result<Document, ImportError> {
        let text = read(path, None)?;
        Document::parse(path, &text)
    }

    /// Parses `text` as the file `path` (includes are read relative to it).
    pub fn parse(path: &Path, text: &str) -> Result<Document, ImportError> {
        let mut doc = Document::default();
        doc.add_file(path, text, None, &mut Vec::new())?;
        Ok(doc)
    }

    /// The root element (the top file's `<materialx>`).
    pub fn root(&self) -> ElementId {
        ElementId(0)
    }

    /// The element `id`.
    pub fn get(&self, id: ElementId) -> &Element {
        &self.elements[id.0 as usize]
    }

    /// The path of file `id`.
    pub fn file(&self, id: FileId) -> &Path {
        &self.files[id.0 as usize]
    }

    /// Every file read, the top file first.
    pub fn files(&self) -> &[PathBuf] {
        &self.files
    }

    /// Where element `id` starts.
    pub fn place(&self, id: ElementId) -> Place {
        let e = self.get(id);
        Place {
            file: self.file(e.file).to_path_buf(),
            line: e.line,
            column: e.column,
        }
    }

    /// The children of `id` that are elements of the document's namespace: an included
    /// file's top-level elements count as children of the element that includes them.
    pub fn children(&self, id: ElementId) -> Vec<ElementId> {
        let mut out = Vec::new();
        self.collect_children(id, &mut out);
        out
    }

    fn collect_children(&self, id: ElementId, out: &mut Vec<ElementId>) {
        for &c in &self.get(id).children {
            if self.get(c).is_include_root {
                self.collect_children(c, out);
            } else {
                out.push(c);
            }
        }
    }

    /// The child of `id` named `name`.
    pub fn child(&self, id: ElementId, name: &str) -> Option<ElementId> {
        self.children(id)
            .into_iter()
            .find(|&c| self.get(c).name == name)
    }

    /// The child of `id` named `name` with tag `category`.
    pub fn child_of(&self, id: ElementId, category: &str, name: &str) -> Option<ElementId> {
        self.children(id).into_iter().find(|&c| {
            let e = self.get(c);
            e.category == category && e.name == name
        })
    }

    /// Attribute `key` of `id` or of the nearest enclosing element that has it (MaterialX's
    /// inherited attributes: `colorspace`, `fileprefix`, `namespace`).
    pub fn inherited(&self, id: ElementId, key: &str) -> Option<&str> {
        let mut at = Some(id);
        while let Some(i) = at {
            let e = self.get(i);
            if let Some(v) = e.attr(key) {
                return Some(v);
            }
            at = e.parent;
        }
        None
    }

    /// The directory of the file element `id` comes from (file names are relative to it).
    pub fn dir_of(&self, id: ElementId) -> PathBuf {
        self.file(self.get(id).file)
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_default()
    }

    fn add_file(
        &mut self,
        path: &Path,
        text: &str,
        parent: Option<ElementId>,
        chain: &mut Vec<PathBuf>,
    ) -> Result<ElementId, ImportError> {
        if self.files.len() >= MAX_FILES {
            return Err(ImportError::Limit {
                file: path.to_path_buf(),
                what: format!("more than {MAX_FILES} files included"),
            });
        }
        let xml = roxmltree::Document::parse(text).map_err(|e| {
            let pos = e.pos();
            ImportError::Xml {
                place: Place {
                    file: path.to_path_buf(),
                    line: pos.row,
                    column: pos.col,
                },
                message: e.to_string(),
            }
        })?;
        let root = xml.root_element();
        let file = FileId(self.files.len() as u32);
        self.files.push(path.to_path_buf());
        let place = |node: roxmltree::Node| {
            let pos = xml.text_pos_at(node.range().start);
            Place {
                file: path.to_path_buf(),
                line: pos.row,
                column: pos.col,
            }
        };
        if root.tag_name().name() != "materialx" {
            return Err(ImportError::Invalid {
                place: place(root),
                message: format!(
                    "the root element is <{}>, not <materialx>",
                    root.tag_name().name()
                ),
            });
        }
        if let Some(version) = root.attribute("version") {
            check_version(version).map_err(|message| ImportError::Invalid {
                place: place(root),
                message,
            })?;
        }
        chain.push(canonical(path));
        let id = self.add_element(root, file, parent, &xml)?;
        self.get_mut(id).is_include_root = parent.is_some();
        let mut stack = vec![(root, id)];
        while let Some((node, id)) = stack.pop() {
            for child in node.children().filter(|c| c.is_element()) {
                if child.tag_name().name() == "include" {
                    let Some(href) = child.attribute("href") else {
                        return Err(ImportError::Invalid {
                            place: place(child),
                            message: "<xi:include> without `href`".into(),
                        });
                    };
                    let target = path.parent().unwrap_or(Path::new("")).join(href);
                    if chain.contains(&canonical(&target)) {
                        return Err(ImportError::Invalid {
                            place: place(child),
                            message: format!("`{href}` includes itself (a cycle of includes)"),
                        });
                    }
                    let text = read(&target, Some(place(child)))?;
                    self.add_file(&target, &text, Some(id), chain)?;
                    continue;
                }
                let cid = self.add_element(child, file, Some(id), &xml)?;
                stack.push((child, cid));
            }
        }
        chain.pop();
        Ok(id)
    }

    fn get_mut(&mut self, id: ElementId) -> &mut Element {
        &mut self.elements[id.0 as usize]
    }

    fn add_element(
        &mut self,
        node: roxmltree::Node,
        file: FileId,
        parent: Option<ElementId>,
        xml: &roxmltree::Document,
    ) -> Result<ElementId, ImportError> {
        if self.elements.len() >= MAX_ELEMENTS {
            return Err(ImportError::Limit {
                file: self.file(file).to_path_buf(),
                what: format!("more than {MAX_ELEMENTS} elements"),
            });
        }
        let pos = xml.text_pos_at(node.range().start);
        let id = ElementId(self.elements.len() as u32);
        self.elements.push(Element {
            category: node.tag_name().name().to_string(),
            name: node.attribute("name").unwrap_or("").to_string(),
            attributes: node
                .attributes()
                .filter(|a| a.name() != "name")
                .map(|a| (a.name().to_string(), a.value().to_string()))
                .collect(),
            children: Vec::new(),
            parent,
            file,
            line: pos.row,
            column: pos.col,
            is_include_root: false,
        });
        if let Some(p) = parent {
            self.get_mut(p).children.push(id);
        }
        Ok(id)
    }
}

/// MaterialX 1.38 and 1.39 documents are read as 1.39 (the node set poxel implements);
/// older ones need MaterialX's own upgrade first.
fn check_version(version: &str) -> Result<(), String> {
    let mut parts = version.split('.').map(|p| p.trim().parse::<u32>());
    match (parts.next(), parts.next()) {
        (Some(Ok(1)), Some(Ok(minor))) if (38..=39).contains(&minor) => Ok(()),
        (Some(Ok(major)), Some(Ok(minor))) => Err(format!(
            "MaterialX {major}.{minor} documents are not read (1.38 and 1.39 are): upgrade it \
             with MaterialX (e.g. `python -c \"import MaterialX as mx; d = mx.createDocument(); \
             mx.readFromXmlFile(d, 'in.mtlx'); mx.writeToXmlFile(d, 'out.mtlx')\"`)"
        )),
        _ => Err(format!(
            "`version=\"{version}\"` is not a MaterialX version"
        )),
    }
}

fn canonical(path: &Path) -> PathBuf {
    path.canonicalize().unwrap_or_else(|_| path.to_path_buf())
}

/// The text of `path`: a regular file, at most [`MAX_FILE_BYTES`], UTF-8.
fn read(path: &Path, from: Option<Place>) -> Result<String, ImportError> {
    let io = |message: String| ImportError::Read {
        file: path.to_path_buf(),
        from: from.clone(),
        message,
    };
    let meta = std::fs::metadata(path).map_err(|e| io(e.to_string()))?;
    if !meta.is_file() {
        return Err(io("not a regular file".into()));
    }
    if meta.len() > MAX_FILE_BYTES {
        return Err(io(format!(
            "{} bytes, more than the {MAX_FILE_BYTES} read",
            meta.len()
        )));
    }
    let bytes = std::fs::read(path).map_err(|e| io(e.to_string()))?;
    String::from_utf8(bytes).map_err(|e| io(format!("not UTF-8 ({e})")))
}
