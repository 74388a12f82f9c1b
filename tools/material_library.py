#!/usr/bin/env python3
"""Writes examples/scenes/material_library.toml: a grid of spheres, each with its own material.

Almost every material is `open_pbr_surface()` with its own parameter block (`params`), so the
scene is one shader graph and a couple of hundred parameter sets: metals, plastics, glass,
coated (car paint), fuzz (velvet, cloth), thin film, rough diffuse, translucent, emissive.
A few are textured (`texture_map`) or procedural (`checker`, `marble`, `wood`) patterns
feeding `base_color` through `kd`.

    python3 tools/material_library.py            # rewrites the scene
    python3 tools/material_library.py --check    # exits 1 if the checked-in file differs

Metal colours: reflectance at normal incidence (base_color) and the 82° edge tint
(specular_color) in linear Rec.709, rounded from the usual measured-IOR tables (the
aluminium is MaterialX's open_pbr_aluminum_brushed example); glass, pearl and velvet follow
MaterialX's OpenPbr examples (examples/OpenPbr/*.mtlx, Apache-2.0).
"""

import colorsys
import sys
from pathlib import Path

OUT = Path(__file__).resolve().parent.parent / "examples" / "scenes" / "material_library.toml"

COLUMNS = 16
SPACING = 1.0
RADIUS = 0.42

METALS = [
    ("gold", (1.0, 0.766, 0.336), (0.995, 0.974, 0.747)),
    ("copper", (0.955, 0.638, 0.538), (0.998, 0.906, 0.892)),
    ("silver", (0.972, 0.960, 0.915), (0.996, 0.995, 0.986)),
    ("aluminium", (0.912, 0.914, 0.920), (0.970, 0.979, 0.988)),
    ("iron", (0.560, 0.570, 0.580), (0.780, 0.780, 0.780)),
    ("titanium", (0.542, 0.497, 0.449), (0.810, 0.790, 0.760)),
    ("chromium", (0.549, 0.556, 0.554), (0.760, 0.770, 0.780)),
    ("nickel", (0.660, 0.609, 0.526), (0.850, 0.820, 0.770)),
    ("platinum", (0.673, 0.637, 0.585), (0.870, 0.850, 0.810)),
    ("brass", (0.910, 0.778, 0.423), (0.990, 0.950, 0.800)),
    ("cobalt", (0.662, 0.655, 0.634), (0.840, 0.840, 0.830)),
    ("zinc", (0.664, 0.824, 0.850), (0.900, 0.940, 0.950)),
]


def hue(h, s=0.75, v=0.8):
    return colorsys.hsv_to_rgb(h, s, v)


def fmt(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (tuple, list)):
        return "[" + ", ".join(f"{x:.3f}" for x in v) + "]"
    return f"{v:.3f}"


def materials():
    """(name, shader, params) for every sphere, in grid order."""
    out = []
    std = "open_pbr_surface()"
    # Metals at five roughnesses: 0 is the mirror (traced), the others GGX.
    for rough in (0.0, 0.15, 0.3, 0.5, 0.7):
        for name, f0, tint in METALS:
            out.append((f"{name}_r{int(rough * 100):02d}", std, {
                "base_color": f0, "base_metalness": 1.0, "specular_color": tint,
                "specular_roughness": rough}))
    # Plastics: twelve hues at four roughnesses, plus glossy black and white.
    for rough in (0.05, 0.25, 0.5, 0.8):
        for i in range(12):
            out.append((f"plastic_{i:02d}_r{int(rough * 100):02d}", std, {
                "base_color": hue(i / 12.0), "specular_roughness": rough}))
    out.append(("plastic_black", std, {"base_color": (0.02, 0.02, 0.02), "specular_roughness": 0.2}))
    out.append(("plastic_white", std, {"base_color": (0.9, 0.9, 0.9), "specular_roughness": 0.2}))
    # Matte: no specular at all, and rough diffuse (Oren–Nayar).
    for i, r in enumerate((0.0, 0.5, 1.0)):
        out.append((f"matte_clay_{i}", std, {
            "base_color": (0.62, 0.38, 0.26), "specular_weight": 0.0, "base_diffuse_roughness": r}))
        out.append((f"matte_stone_{i}", std, {
            "base_color": (0.45, 0.45, 0.42), "specular_weight": 0.3, "specular_roughness": 0.7,
            "base_diffuse_roughness": r}))
    for i in range(6):
        out.append((f"matte_rough_{i}", std, {
            "base_color": hue(i / 6.0, 0.5, 0.7), "specular_roughness": 0.5,
            "base_diffuse_roughness": 1.0}))
    # Glass (MaterialX's open_pbr_glass: ior 1.52, smooth), water, diamond, tinted glasses.
    out.append(("glass", std, {"specular_roughness": 0.0, "specular_ior": 1.52, "transmission_weight": 1.0}))
    out.append(("water", std, {"specular_roughness": 0.0, "specular_ior": 1.33, "transmission_weight": 1.0}))
    out.append(("diamond", std, {"specular_roughness": 0.0, "specular_ior": 2.42, "transmission_weight": 1.0}))
    for i in range(12):
        out.append((f"glass_tinted_{i}", std, {
            "specular_roughness": 0.0, "specular_ior": 1.5, "transmission_weight": 1.0,
            "transmission_color": hue(i / 12.0, 0.5, 1.0)}))
    out.append(("glass_bubble", std, {
        "specular_roughness": 0.0, "transmission_weight": 1.0, "geometry_thin_walled": True}))
    # Car paint: a coloured (partly metallic) base under a clear coat.
    for i in range(10):
        out.append((f"car_paint_{i}", std, {
            "base_color": hue(i / 10.0, 0.85, 0.7), "base_metalness": 0.4 if i % 2 else 0.0,
            "specular_roughness": 0.4, "coat_weight": 1.0, "coat_roughness": 0.0 if i < 5 else 0.15,
            "coat_ior": 1.5}))
    for i in range(6):
        out.append((f"lacquer_{i}", std, {
            "base_color": hue(0.05 + i / 6.0, 0.6, 0.5), "coat_weight": 1.0,
            "coat_color": (1.0, 0.85, 0.6), "coat_roughness": 0.2, "coat_darkening": i / 5.0}))
    # Fuzz: MaterialX's velvet, then cloth colours.
    out.append(("velvet", std, {
        "base_color": (0.02, 0.02, 0.02), "specular_roughness": 0.8, "fuzz_weight": 1.0,
        "fuzz_color": (0.4, 0.4, 0.4), "fuzz_roughness": 0.5}))
    for i in range(15):
        c = hue(i / 15.0, 0.7, 0.6)
        out.append((f"cloth_{i:02d}", std, {
            "base_color": tuple(x * 0.5 for x in c), "specular_weight": 0.2, "specular_roughness": 0.8,
            "fuzz_weight": 1.0, "fuzz_color": c, "fuzz_roughness": 0.3 + 0.05 * (i % 6)}))
    # Thin film: MaterialX's pearl (subsurface read as its colour), soap-bubble-like films
    # on a dark dielectric and on metal.
    out.append(("pearl", std, {
        "base_color": (0.8, 0.75, 0.7), "specular_roughness": 0.35, "subsurface_weight": 1.0,
        "subsurface_color": (0.8, 0.75, 0.7), "coat_weight": 1.0, "coat_roughness": 0.15,
        "coat_ior": 1.68, "thin_film_weight": 1.0, "thin_film_thickness": 0.42, "thin_film_ior": 2.0}))
    for i in range(6):
        out.append((f"film_{i}", std, {
            "base_color": (0.03, 0.03, 0.04), "specular_roughness": 0.05, "thin_film_weight": 1.0,
            "thin_film_thickness": 0.25 + 0.1 * i, "thin_film_ior": 1.45}))
    for i in range(5):
        out.append((f"anodized_{i}", std, {
            "base_color": METALS[1 + 2 * i][1], "base_metalness": 1.0, "specular_roughness": 0.2,
            "thin_film_weight": 1.0, "thin_film_thickness": 0.3 + 0.08 * i, "thin_film_ior": 1.8}))
    # Emissive (seen, not light sources: they set no `emission` field).
    for i in range(6):
        out.append((f"lamp_{i}", std, {
            "base_color": (0.1, 0.1, 0.1), "emission_luminance": 0.6 + 0.15 * i,
            "emission_color": hue(i / 6.0, 0.5, 1.0)}))
    # Translucent.
    for i in range(4):
        out.append((f"ghost_{i}", std, {"base_color": hue(i / 4.0), "geometry_opacity": 0.25 + 0.2 * i}))
    # Textured and procedural: the pattern sets `kd`, which becomes base_color.
    textures = ["bullet_textured/checker_blue.png", "bullet_textured/checker_grid.jpg",
                "bullet_textured/cube.png", "learnwgpu_cube_normalmap/cube-diffuse.jpg",
                "spot/spot_texture.png"]
    for i, t in enumerate(textures):
        out.append((f"textured_{i}", f'texture_map("{t}") >> open_pbr_surface(base_color: kd)', {
            "specular_roughness": 0.3 + 0.1 * i}))
    out.append(("textured_metal", f'texture_map("{textures[4]}") >> open_pbr_surface(base_color: kd)', {
        "base_metalness": 1.0, "specular_roughness": 0.25}))
    procedural = [
        ("checker", "checker(scale: 8.0)", {}),
        ("checker_coated", "checker(scale: 12.0, a: color(0.8, 0.1, 0.1), b: color(0.9))",
         {"coat_weight": 1.0}),
        ("marble", "marble()", {"specular_roughness": 0.1}),
        ("marble_green", "marble(base: color(0.2, 0.5, 0.3), vein: color(0.02, 0.08, 0.04))",
         {"coat_weight": 1.0, "coat_roughness": 0.05}),
        ("wood", "wood()", {"specular_roughness": 0.6}),
        ("wood_varnished", "wood(rings: 12.0)", {"coat_weight": 1.0, "coat_color": (1.0, 0.9, 0.7)}),
        ("wood_metal", "wood(pale: color(0.95, 0.8, 0.4), dark: color(0.6, 0.4, 0.2))",
         {"base_metalness": 1.0, "specular_roughness": 0.3}),
        ("checker_fuzz", "checker(scale: 6.0, a: color(0.5, 0.1, 0.3), b: color(0.1))",
         {"fuzz_weight": 1.0, "fuzz_color": (0.8, 0.6, 0.7)}),
    ]
    for name, pattern, params in procedural:
        out.append((name, f"{pattern} >> open_pbr_surface(base_color: kd)", params))
    return out


def scene():
    mats = materials()
    rows = (len(mats) + COLUMNS - 1) // COLUMNS
    lines = [
        "# GENERATED by tools/material_library.py — edit that and run",
        "# `python3 tools/material_library.py`, do not edit this file by hand.",
        "#",
        f"# The material library: {len(mats)} spheres, each with its own material. Nearly all share",
        "# one shader graph, `open_pbr_surface()` (compiler/std/openpbr.pxl, docs/openpbr.md), and",
        "# differ only in their parameter blocks (`params`): metals at five roughnesses, plastics,",
        "# matte and rough diffuse, glass, car paint and lacquer (coat), velvet and cloth (fuzz),",
        "# thin film, emissive, translucent; a few feed base_color from a texture or a procedural",
        "# pattern through `kd`. Two area lights (visible in the mirrors as emissive quads) and a",
        "# uniform sky (an environment light and the same background) light the spheres above a grey floor.",
        "# open_pbr_surface is direct light plus traced mirrors and glass: its glossy lobes see the",
        "# sky only through the environment light's cosine-distributed samples, hence the sparkle",
        "# on the low-roughness metals; `path_open_pbr()` with the same params (a BSDF-sampled",
        "# bounce, MIS) removes it at about five times the render time.",
        "",
        "[render]",
        "size = [768, 640]",
        "spp = 16",
        "max_depth = 4",
        "background = [0.2, 0.22, 0.27]",
        "",
        "[camera]",
        f"position = [0.0, {rows * 1.0:.2f}, {-rows * 1.15:.2f}]",
        f"look_at = [0.0, -1.0, {-rows * SPACING * 0.02:.2f}]",
        "fov = 45.0",
        "",
        "[[lights]]",
        'type = "environment"',
        "radiance = [0.2, 0.22, 0.27]",
        "",
        "# The area lights: emissive quads facing down (mesh lights, which mirrors see).",
        "[materials.light_warm]",
        'shader = "emission()"',
        "emission = [10.0, 9.5, 8.8]",
        "",
        "[materials.light_cool]",
        'shader = "emission()"',
        "emission = [5.0, 5.6, 6.9]",
        "",
        "[[objects]]",
        'type = "quad"',
        "corner = [-9.0, 16.0, -8.0]",
        "edge_u = [7.0, 0.0, 0.0]",
        "edge_v = [0.0, 0.0, 7.0]",
        'material = "light_warm"',
        "",
        "[[objects]]",
        'type = "quad"',
        "corner = [4.0, 15.0, 1.0]",
        "edge_u = [6.0, 0.0, 0.0]",
        "edge_v = [0.0, 0.0, 6.0]",
        'material = "light_cool"',
        "",
        "[materials.floor]",
        'shader = "open_pbr_surface()"',
        "params = { base_color = [0.35, 0.35, 0.35], specular_roughness = 0.6 }",
        "",
        "[[objects]]",
        'type = "plane"',
        f"point = [0.0, {-RADIUS:.2f}, 0.0]",
        "normal = [0.0, 1.0, 0.0]",
        "size = 60.0",
        'material = "floor"',
        "",
    ]
    for i, (name, shader, params) in enumerate(mats):
        lines.append(f"[materials.{name}]")
        lines.append("shader = " + '"' + shader.replace('"', '\\"') + '"')
        if params:
            lines.append("params = { " + ", ".join(f"{k} = {fmt(v)}" for k, v in params.items()) + " }")
        lines.append("")
    for i, (name, _, _) in enumerate(mats):
        row, col = divmod(i, COLUMNS)
        x = (col - (COLUMNS - 1) / 2) * SPACING
        z = (row - (rows - 1) / 2) * SPACING
        lines += [
            "[[objects]]",
            'type = "sphere"',
            f"center = [{x:.2f}, 0.0, {z:.2f}]",
            f"radius = {RADIUS}",
            "rings = 16",
            f'material = "{name}"',
            "",
        ]
    return "\n".join(lines)


def main():
    text = scene()
    if "--check" in sys.argv[1:]:
        sys.exit(0 if OUT.read_text() == text else 1)
    OUT.write_text(text)
    print(f"wrote {OUT} ({len(materials())} materials)")


if __name__ == "__main__":
    main()
