"""Independent references for the McGuire Cornell box (CornellBox-Original), made with
Mitsuba 3's path tracer: the region means pinned in renderer/tests/global_illumination.rs.

    python3 -m venv /tmp/mi && /tmp/mi/bin/pip install mitsuba numpy
    /tmp/mi/bin/python tools/reference/mitsuba_cornell.py examples/scenes/mcguire_cornell/CornellBox-Original.obj

renders, at 128x128 and 4096 samples per pixel, the converged global illumination
(max_depth -1, Russian roulette) and the direct light alone (max_depth 2), and prints the
mean radiance of each region of REGIONS (pixel rectangles that each lie inside one face, found
with Mitsuba's normal AOV). The scene matches the poxel scene in the test: camera at
(0, 1, 3.4) looking at (0, 1, 0), vertical field of view 39.3 degrees, a box pixel filter;
every surface a two-sided Lambertian of its MTL Kd (poxel shades both sides); the light a
one-sided area emitter of its MTL Ke facing down, and black on its back and for reflection
(poxel's `emission()` does not reflect).
"""
import os
import sys
import tempfile

import mitsuba as mi
import numpy as np

mi.set_variant("scalar_rgb")

# (first row, end row, first column, end column) at 128x128.
REGIONS = {
    "ceiling": (0, 8, 8, 119),
    "right_wall": (24, 105, 106, 128),
    "left_wall": (13, 66, 0, 10),
    "back_wall": (26, 84, 68, 103),
    "tall_box_front": (55, 115, 37, 59),
    "short_box_front": (92, 126, 62, 98),
    "floor": (120, 128, 9, 59),
}


def read_obj(obj):
    """The OBJ's vertices, its faces per material, and the MTL's Kd and Ke."""
    text = open(obj).read()
    mtl = os.path.join(os.path.dirname(obj), text.split("mtllib")[1].split()[0])
    kd, ke, name = {}, {}, None
    for line in open(mtl):
        t = line.split("#")[0].split()
        if not t:
            continue
        if t[0] == "newmtl":
            name = t[1]
        elif t[0] in ("Kd", "Ke"):
            (kd if t[0] == "Kd" else ke)[name] = [float(x) for x in t[1:4]]
    verts, faces, cur = [], {}, None
    for line in text.splitlines():
        t = line.split()
        if not t:
            continue
        if t[0] == "v":
            verts.append([float(x) for x in t[1:4]])
        elif t[0] == "usemtl":
            cur = t[1]
        elif t[0] == "f":
            idx = [int(x.split("/")[0]) for x in t[1:]]
            faces.setdefault(cur, []).append([i - 1 if i > 0 else len(verts) + i for i in idx])
    return verts, faces, kd, ke


def scene(obj, size, spp, max_depth):
    verts, faces, kd, ke = read_obj(obj)
    tmp = tempfile.mkdtemp()
    d = {
        "type": "scene",
        "integrator": {"type": "path", "max_depth": max_depth},
        "sensor": {
            "type": "perspective",
            "fov": 39.3,
            "fov_axis": "y",
            "to_world": mi.ScalarTransform4f().look_at(
                origin=[0, 1, 3.4], target=[0, 1, 0], up=[0, 1, 0]
            ),
            "film": {
                "type": "hdrfilm",
                "width": size,
                "height": size,
                "rfilter": {"type": "box"},
                "pixel_format": "rgb",
            },
            "sampler": {"type": "independent", "sample_count": spp},
        },
    }
    for m, fs in faces.items():
        path = os.path.join(tmp, m + ".obj")
        with open(path, "w") as f:
            for v in verts:
                f.write("v %r %r %r\n" % tuple(v))
            for face in fs:
                f.write("f " + " ".join(str(i + 1) for i in face) + "\n")
        shape = {"type": "obj", "filename": path, "face_normals": True}
        diffuse = {"type": "diffuse", "reflectance": {"type": "rgb", "value": kd[m]}}
        if any(ke.get(m, [0, 0, 0])):
            shape["emitter"] = {"type": "area", "radiance": {"type": "rgb", "value": ke[m]}}
            shape["bsdf"] = {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0, 0, 0]}}
        else:
            shape["bsdf"] = {"type": "twosided", "bsdf": diffuse}
        d[m] = shape
    return d


def main():
    obj = sys.argv[1]
    spp = int(sys.argv[2]) if len(sys.argv) > 2 else 4096
    for label, depth in (("global illumination", -1), ("direct light", 2)):
        img = np.array(mi.render(mi.load_dict(scene(obj, 128, spp, depth))))[..., :3]
        print(f"{label} ({spp} spp): image mean {img.mean(axis=(0, 1)).tolist()}")
        for k, (y0, y1, x0, x1) in REGIONS.items():
            m = img[y0:y1, x0:x1].reshape(-1, 3).mean(axis=0)
            print(f'    ("{k}", [{m[0]:.6f}, {m[1]:.6f}, {m[2]:.6f}]),')


main()
