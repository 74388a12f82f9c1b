#!/usr/bin/env python3
"""Regenerate the MaterialX goldens: every output of every node graph of the documents in
materialx/tests/golden/*.mtlx, rendered by MaterialX itself (its GLSL code generator and its
GlslRenderer), into materialx/tests/golden/<document>.exr. renderer/tests/materialx_golden.rs
bakes the same outputs with `poxel_renderer::bake::bake` and compares; it needs no Python.

Setup (Debian/Ubuntu; the render runs headless on Mesa's software rasterizer, llvmpipe):

    apt-get install -y xvfb xauth libgl1-mesa-dri libegl1 mesa-utils
    python3 -m venv /tmp/mx
    /tmp/mx/bin/pip install materialx==1.39.5 OpenEXR

Regenerate (from the repository root):

    xvfb-run -a /tmp/mx/bin/python tools/materialx_goldens.py

Options: `--size WxH` (default 32x24), `--check` (render and compare with the committed
goldens instead of writing them; exit status 1 when they differ), and document names to do
only those (`math shapes`).

How each output is rendered: the output's GLSL shader (as MaterialX generates it for any
element) is drawn on a quad spanning the viewport with identity world, view and projection
matrices: position (object and world) (2u - 1, 2v - 1, 0), texture coordinates (u, v) from
(0, 0) at the bottom left to (1, 1) at the top right, normal (0, 0, 1), and MaterialX's own
tangents from the texture coordinates: tangent (1, 0, 0), bitangent (0, 1, 0). That is the
sample poxel bake evaluates (docs/materialx.md). (MaterialX's `renderTextureSpace` places
position and texture coordinates the same way but binds no normal or tangent, so a quad mesh
is drawn instead.) The framebuffer is float32; captured rows run bottom-up and are written
top row first. Channels: `GRAPH/OUTPUT.R`, `.G`, `.B` — a float output in all three, a vector2
in R and G (B = 0), a color3 or vector3 in R, G, B; a color4 or vector4 output adds its fourth
component as `GRAPH/OUTPUT.A` (as `poxel bake` writes alpha). Alpha blending is off, so the
framebuffer's alpha is the output's fourth component as computed.
"""

import argparse
import os
import sys
import tempfile

import numpy as np
import OpenEXR
import MaterialX as mx
from MaterialX import PyMaterialXGenGlsl as mx_gen_glsl
from MaterialX import PyMaterialXGenShader as mx_gen_shader
from MaterialX import PyMaterialXRender as mx_render
from MaterialX import PyMaterialXRenderGlsl as mx_render_glsl

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
GOLDEN = os.path.join(ROOT, "materialx", "tests", "golden")

# The baked quad: corners at position (+-1, +-1, 0), texture coordinates (0..1, 0..1), facing +z.
QUAD_OBJ = """v -1 -1 0
v 1 -1 0
v 1 1 0
v -1 1 0
vt 0 0
vt 1 0
vt 1 1
vt 0 1
vn 0 0 1
f 1/1/1 2/2/1 3/3/1
f 1/1/1 3/3/1 4/4/1
"""


class Oracle:
    """MaterialX's standard library, GLSL generator and renderer, drawing the baked quad."""

    def __init__(self, width, height, workdir):
        self.width, self.height = width, height
        self.search_path = mx.getDefaultDataSearchPath()
        self.stdlib = mx.createDocument()
        mx.loadLibraries(mx.getDefaultDataLibraryFolders(), self.search_path, self.stdlib)

        self.renderer = mx_render_glsl.GlslRenderer.create(width, height, mx_render.BaseType.FLOAT)
        self.renderer.initialize()
        self.renderer.setImageHandler(
            mx_render_glsl.GLTextureHandler.create(mx_render.StbImageLoader.create()))
        quad = os.path.join(workdir, "quad.obj")
        with open(quad, "w") as f:
            f.write(QUAD_OBJ)
        geometry = self.renderer.getGeometryHandler()
        geometry.clearGeometry()
        if not geometry.loadGeometry(mx.FilePath(quad), False):
            sys.exit("MaterialX could not load the quad mesh")
        # Identity world, view and projection: the quad fills the viewport exactly, and object
        # space is world space.
        camera = self.renderer.getCamera()
        camera.setWorldMatrix(mx.Matrix44.IDENTITY)
        camera.setViewMatrix(mx.Matrix44.IDENTITY)
        camera.setProjectionMatrix(mx.Matrix44.IDENTITY)

        self.generator = mx_gen_glsl.GlslShaderGenerator.create()

    def context(self):
        context = mx_gen_shader.GenContext(self.generator)
        context.registerSourceCodeSearchPath(self.search_path)
        # Values as computed: no colour transform on the way out.
        context.getOptions().targetColorSpaceOverride = "lin_rec709"
        return context

    def load(self, path):
        doc = mx.createDocument()
        mx.readFromXmlFile(doc, path)
        doc.setDataLibrary(self.stdlib)
        valid, message = doc.validate()
        if not valid:
            sys.exit(f"{path}: MaterialX finds the document invalid:\n{message}")
        return doc

    def render(self, output):
        """The output's pixels, top row first, as an array (height, width, 3) of float32, or
        (height, width, 4) for a color4 or vector4 output."""
        shader = self.generator.generate("golden", output, self.context())
        self.renderer.createProgram(shader)
        self.renderer.render()
        image = self.renderer.captureImage(None)
        assert (image.getWidth(), image.getHeight()) == (self.width, self.height)
        n = 4 if output.getType() in ("color4", "vector4") else 3
        pixels = np.empty((self.height, self.width, n), dtype=np.float32)
        for y in range(self.height):
            for x in range(self.width):
                # Captured rows run bottom-up.
                pixels[self.height - 1 - y, x] = image.getTexelColor(x, y).asTuple()[:n]
        return pixels


def check_conventions(oracle, workdir):
    """Texture coordinates and position as poxel bake places them, to float precision."""
    path = os.path.join(workdir, "conventions.mtlx")
    with open(path, "w") as f:
        f.write('<?xml version="1.0"?><materialx version="1.39"><nodegraph name="g">'
                '<texcoord name="t" type="vector2" /><position name="p" type="vector3" />'
                '<output name="uv" type="vector2" nodename="t" />'
                '<output name="pos" type="vector3" nodename="p" /></nodegraph></materialx>')
    doc = oracle.load(path)
    w, h = oracle.width, oracle.height
    x = (np.arange(w, dtype=np.float64) + 0.5) / w
    y = 1.0 - (np.arange(h, dtype=np.float64) + 0.5) / h
    u, v = np.meshgrid(x, y)
    uv = np.stack([u, v, np.zeros_like(u)], axis=-1)
    pos = np.stack([2 * u - 1, 2 * v - 1, np.zeros_like(u)], axis=-1)
    for name, want in (("g/uv", uv), ("g/pos", pos)):
        got = oracle.render(doc.getDescendant(name))
        worst = float(np.max(np.abs(got - want)))
        if worst > 1e-6:
            sys.exit(f"MaterialX's render places {name} differently from poxel bake "
                     f"(max |diff| {worst})")


def render_document(oracle, path):
    """Every node graph output of the document at `path`: {"GRAPH/OUTPUT": pixels}."""
    doc = oracle.load(path)
    outputs = {}
    # The document's own graphs (getNodeGraphs would add the standard library's).
    for graph in (e for e in doc.getChildren() if e.isA(mx.NodeGraph)):
        for output in graph.getOutputs():
            try:
                outputs[output.getNamePath()] = oracle.render(output)
            except LookupError as e:
                sys.exit(f"{path}: MaterialX cannot render {output.getNamePath()}: "
                         f"{str(e).splitlines()[0]}")
    if not outputs:
        sys.exit(f"{path}: no node graph outputs")
    return outputs


def write_golden(path, outputs, width, height):
    channels = {}
    for name, pixels in outputs.items():
        for i, c in enumerate("RGBA"[:pixels.shape[2]]):
            channels[f"{name}.{c}"] = np.ascontiguousarray(pixels[:, :, i])
    header = {
        "compression": OpenEXR.ZIP_COMPRESSION,
        "type": OpenEXR.scanlineimage,
        "materialxVersion": mx.getVersionString(),
        "generator": "tools/materialx_goldens.py (MaterialX GlslShaderGenerator + GlslRenderer)",
    }
    with OpenEXR.File(header, channels) as f:
        f.write(path)


def read_golden(path):
    with OpenEXR.File(path, separate_channels=True) as f:
        channels = f.channels()
        names = sorted({n.rsplit(".", 1)[0] for n in channels})
        return {n: np.stack([channels[f"{n}.{c}"].pixels for c in "RGBA"
                             if f"{n}.{c}" in channels], axis=-1)
                for n in names}


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--size", default="32x24", help="WxH of every golden (default 32x24)")
    parser.add_argument("--check", action="store_true",
                        help="compare with the committed goldens instead of writing them")
    parser.add_argument("documents", nargs="*",
                        help="document names in materialx/tests/golden (default: all)")
    args = parser.parse_args()
    width, height = (int(n) for n in args.size.lower().split("x"))

    names = args.documents or sorted(
        f[:-len(".mtlx")] for f in os.listdir(GOLDEN) if f.endswith(".mtlx"))
    with tempfile.TemporaryDirectory() as workdir:
        oracle = Oracle(width, height, workdir)
        check_conventions(oracle, workdir)
        differ = False
        for name in names:
            document = os.path.join(GOLDEN, name + ".mtlx")
            golden = os.path.join(GOLDEN, name + ".exr")
            outputs = render_document(oracle, document)
            if args.check:
                old = read_golden(golden)
                for output, pixels in outputs.items():
                    if output not in old or not np.array_equal(old[output], pixels):
                        print(f"{golden}: {output} differs")
                        differ = True
                for output in old.keys() - outputs.keys():
                    print(f"{golden}: {output} is no longer in the document")
                    differ = True
            else:
                write_golden(golden, outputs, width, height)
                print(f"wrote {os.path.relpath(golden, ROOT)}: {len(outputs)} outputs, "
                      f"{width}x{height}")
    sys.exit(1 if differ else 0)


if __name__ == "__main__":
    main()
