"""McGuire's Cornell box (CornellBox-Original) in Blender's Cycles, set up as poxel renders
`examples/scenes/cornell_box.toml` (path traced) and `examples/scenes/bench/mcguire_direct.toml`
(direct light): the side-by-side timings and converged images of docs/bench.md.

    apt-get install -y blender
    blender -b -P tools/reference/cycles_cornell.py -- \\
        examples/scenes/mcguire_cornell/CornellBox-Original.obj \\
        --size 256 --spp 64 --bounces 64 --threads 2 --out /tmp/cycles_64.exr

renders one image and prints one JSON line (after `CYCLES `): the seconds of the `render()`
call (scene synchronisation and BVH build included: milliseconds for 36 triangles), the camera
paths and the paths per second per thread. `--bounces 0` is direct light, as poxel's
direct-light box (`bench/mcguire_direct.toml`: shadow rays from the first hit only) renders it:
Cycles 3.4 counts the camera ray's hit as bounce 0 and still samples lights there, and the means
agree to 0.13 % at 64 spp; `--bounces 1` adds one diffuse bounce (a mean 12 % higher).

The scene matches poxel's: camera at (0, 1, 3.4) in the OBJ's frame looking at (0, 1, 0),
vertical field of view 39.3 degrees, a 1-pixel box filter; every surface a Lambertian of its
MTL Kd; the light its MTL Ke as emission from its front side, black from behind (poxel's
`emission()`); the tall box's duplicated front face removed. No denoiser, no adaptive sampling, no clamping, no
light tree; Russian roulette as Cycles does it by default (from the third bounce on, like
`path_lambert()`).

`--mesh FILE.obj` adds a mesh (the scale measurement, docs/bench.md "Scale"):

    cargo run --release -p poxel-renderer --example displaced_sphere -- 1000000 /tmp/sphere
    blender -b -P tools/reference/cycles_cornell.py -- \\
        examples/scenes/mcguire_cornell/CornellBox-Empty-RG.obj --mesh /tmp/sphere/displaced_sphere.obj \\
        --size 256 --spp 16 --bounces 64 --threads 2 --out /tmp/cycles_sphere.exr

The JSON line then also gives the mesh's triangles and the seconds of Blender's OBJ import
(`render()`'s seconds include Cycles' BVH build).
"""
import argparse
import json
import math
import sys
import time

import bmesh
import bpy


def parse_args():
    argv = sys.argv[sys.argv.index("--") + 1 :] if "--" in sys.argv else []
    p = argparse.ArgumentParser()
    p.add_argument("obj")
    p.add_argument("--size", type=int, default=256)
    p.add_argument("--spp", type=int, default=64)
    p.add_argument("--bounces", type=int, default=64)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", required=True)
    p.add_argument(
        "--mesh",
        help="another OBJ (in the box's frame, no MTL needed) drawn as the white Lambertian, "
        "as tools/displaced_sphere.rs puts its sphere in CornellBox-Empty-RG",
    )
    return p.parse_args(argv)


def mtl_colours(obj_path):
    """Kd and Ke of each material of the OBJ's MTL file."""
    mtl = None
    with open(obj_path) as f:
        for line in f:
            if line.startswith("mtllib"):
                mtl = line.split(None, 1)[1].strip()
    colours, name = {}, None
    with open(obj_path.rsplit("/", 1)[0] + "/" + mtl) as f:
        for line in f:
            words = line.split()
            if not words:
                continue
            if words[0] == "newmtl":
                name = words[1]
                colours[name] = {"Kd": (0.0, 0.0, 0.0), "Ke": (0.0, 0.0, 0.0)}
            elif words[0] in ("Kd", "Ke") and name:
                colours[name][words[0]] = tuple(float(x) for x in words[1:4])
    return colours


def drop_duplicate_faces(mesh):
    """Removes every face of `mesh` whose vertex positions (as a set) an earlier face has."""
    bm = bmesh.new()
    bm.from_mesh(mesh)
    seen, duplicates = set(), []
    for face in bm.faces:
        key = frozenset(tuple(round(c, 6) for c in v.co) for v in face.verts)
        if key in seen:
            duplicates.append(face)
        seen.add(key)
    bmesh.ops.delete(bm, geom=duplicates, context="FACES_ONLY")
    bm.to_mesh(mesh)
    bm.free()


def main():
    args = parse_args()
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    # The OBJ is Y-up; Blender's importer turns it Z-up: (x, y, z) -> (x, -z, y).
    bpy.ops.wm.obj_import(filepath=args.obj, forward_axis="NEGATIVE_Z", up_axis="Y")
    colours = mtl_colours(args.obj)
    box_objects = list(scene.objects)
    # The OBJ gives the tall box's front face twice (its "bottom face" repeats the front's
    # vertices): Cycles' rays leaving one copy hit the other (it skips only the primitive they
    # left), which darkens the face; poxel's offset rays leave both behind. Drop the copy.
    for obj in box_objects:
        if obj.type == "MESH":
            drop_duplicate_faces(obj.data)
    mesh_seconds, mesh_triangles = 0.0, 0
    if args.mesh:
        start = time.perf_counter()
        bpy.ops.wm.obj_import(filepath=args.mesh, forward_axis="NEGATIVE_Z", up_axis="Y")
        mesh_seconds = time.perf_counter() - start
        white = bpy.data.materials.new("mesh")
        colours["mesh"] = {"Kd": (0.725, 0.71, 0.68), "Ke": (0.0, 0.0, 0.0)}
        for obj in scene.objects:
            if obj.type == "MESH" and obj not in box_objects:
                obj.data.materials.clear()
                obj.data.materials.append(white)
                mesh_triangles += sum(len(p.vertices) - 2 for p in obj.data.polygons)
    for obj in scene.objects:
        for slot in obj.material_slots:
            m = slot.material
            name = m.name.split(".")[0]
            kd, ke = colours[name]["Kd"], colours[name]["Ke"]
            m.use_nodes = True
            nodes, links = m.node_tree.nodes, m.node_tree.links
            nodes.clear()
            out = nodes.new("ShaderNodeOutputMaterial")
            if max(ke) > 0.0:
                # One-sided and not reflecting, as poxel's `emission()`: black from behind.
                emission = nodes.new("ShaderNodeEmission")
                strength = max(ke)
                emission.inputs["Color"].default_value = (*[c / strength for c in ke], 1.0)
                emission.inputs["Strength"].default_value = strength
                black = nodes.new("ShaderNodeEmission")
                black.inputs["Strength"].default_value = 0.0
                geometry = nodes.new("ShaderNodeNewGeometry")
                shader = nodes.new("ShaderNodeMixShader")
                links.new(geometry.outputs["Backfacing"], shader.inputs["Fac"])
                links.new(emission.outputs[0], shader.inputs[1])
                links.new(black.outputs[0], shader.inputs[2])
            else:
                shader = nodes.new("ShaderNodeBsdfDiffuse")
                shader.inputs["Color"].default_value = (*kd, 1.0)
                shader.inputs["Roughness"].default_value = 0.0
            links.new(shader.outputs[0], out.inputs["Surface"])
    world = bpy.data.worlds.new("black")
    world.use_nodes = True
    world.node_tree.nodes["Background"].inputs["Strength"].default_value = 0.0
    scene.world = world

    cam_data = bpy.data.cameras.new("camera")
    cam_data.sensor_fit = "VERTICAL"
    cam_data.angle_y = math.radians(39.3)
    cam = bpy.data.objects.new("camera", cam_data)
    scene.collection.objects.link(cam)
    # OBJ (0, 1, 3.4) looking along -z: Blender (0, -3.4, 1) looking along +y.
    cam.location = (0.0, -3.4, 1.0)
    cam.rotation_euler = (math.radians(90.0), 0.0, 0.0)
    scene.camera = cam

    scene.render.engine = "CYCLES"
    c = scene.cycles
    c.device = "CPU"
    c.samples = args.spp
    c.use_adaptive_sampling = False
    c.use_denoising = False
    c.seed = args.seed
    c.max_bounces = args.bounces
    c.diffuse_bounces = args.bounces
    c.glossy_bounces = args.bounces
    c.transmission_bounces = args.bounces
    c.transparent_max_bounces = args.bounces
    c.volume_bounces = 0
    c.caustics_reflective = True
    c.caustics_refractive = True
    c.sample_clamp_direct = 0.0
    c.sample_clamp_indirect = 0.0
    c.blur_glossy = 0.0
    c.filter_type = "BOX"
    c.filter_width = 1.0
    if hasattr(c, "use_light_tree"):
        c.use_light_tree = False
    scene.render.threads_mode = "FIXED"
    scene.render.threads = args.threads
    scene.render.resolution_x = args.size
    scene.render.resolution_y = args.size
    scene.render.resolution_percentage = 100
    scene.render.use_persistent_data = False
    scene.render.image_settings.file_format = "OPEN_EXR"
    scene.render.image_settings.color_depth = "32"
    scene.render.image_settings.exr_codec = "NONE"
    scene.view_settings.view_transform = "Standard"
    scene.render.filepath = args.out

    start = time.perf_counter()
    bpy.ops.render.render(write_still=True)
    seconds = time.perf_counter() - start
    paths = args.size * args.size * args.spp
    print(
        "CYCLES "
        + json.dumps(
            {
                "size": args.size,
                "spp": args.spp,
                "bounces": args.bounces,
                "threads": args.threads,
                "seconds": seconds,
                "paths": paths,
                "paths_per_second_per_thread": paths / seconds / args.threads,
                "output": args.out,
                "mesh": args.mesh,
                "mesh_triangles": mesh_triangles,
                "mesh_import_seconds": mesh_seconds,
                "blender": bpy.app.version_string,
            }
        ),
        flush=True,
    )


main()
