# Opens a nephele OpenVDB export in Blender and renders it with Cycles.
#
#   blender -b --factory-startup --python scripts/blender_render_vdb.py -- CLOUDS.vdb OUT.png|OUT.exr
#       [--scene SCENE.json] [--samples N] [--bounces N] [--density-scale S] [--seed N] [--check]
#
# Two modes:
#
# - With --scene SCENE.json (written by `nephele render ... --scene SCENE.json`) it reproduces
#   that nephele render in Cycles: the same camera (orthographic satellite view, or perspective
#   with nephele's eye, orientation and vertical field of view), the same pixel count, a Sun lamp
#   along nephele's sun direction with nephele's irradiance E_sun = pi (a white Lambertian under
#   an overhead sun has radiance 1, in Cycles as in nephele: a Sun lamp's strength is its
#   irradiance in W/m^2), the sun's colour, a Principled Volume whose density is the grid times
#   --density-scale (default 1: `nephele export` writes extinction in 1/km and one Blender unit
#   is one kilometre), Color = the albedo and Absorption Color black (so scattering = albedo x
#   extinction), Anisotropy = nephele's Henyey-Greenstein g, no world light (black, strength 0),
#   pixel filter 0.01 px (nephele samples each pixel at its centre). --bounces N sets Cycles'
#   volume bounces (0: single scattering only, as `nephele render --octaves 1 --ambient 0
#   --no-atmosphere`; 128 or more for the path-traced multiple-scattering reference); no other
#   bounces (no ground). Write .exr for linear radiance, comparable with nephele's .exr.
#
# - Without --scene it is a quick look: a sun and a camera looking down at 35 degrees. With
#   --check the scene is rendered a second time without the volume and the script exits 1 unless
#   the clouds change the picture (used by nephele's tests).
#
# The volume is in kilometres (1 Blender unit = 1 km; x east, y north, z up: nephele's world
# frame has y south, so its y is negated here).
import json
import math
import sys

import bpy
from mathutils import Matrix, Vector

USAGE = ("usage: blender -b --factory-startup --python blender_render_vdb.py -- CLOUDS.vdb OUT.png|OUT.exr "
         "[--scene SCENE.json] [--samples N] [--bounces N] [--density-scale S] [--seed N] [--check]")

argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []


def option(name, default, kind):
    if name not in argv:
        return default
    i = argv.index(name)
    if i + 1 >= len(argv):
        print(USAGE)
        sys.exit(2)
    value = kind(argv[i + 1])
    del argv[i:i + 2]
    return value


scene_path = option("--scene", None, str)
samples = option("--samples", None, int)
bounces = option("--bounces", None, int)
density_scale = option("--density-scale", None, float)
seed = option("--seed", 1, int)
check = "--check" in argv
argv = [a for a in argv if a != "--check"]
if len(argv) != 2:
    print(USAGE)
    sys.exit(2)
vdb_path, out_path = argv

bpy.ops.wm.read_factory_settings(use_empty=True)
scene = bpy.context.scene
bpy.ops.object.volume_import(filepath=vdb_path, align="WORLD", location=(0, 0, 0))
volume = bpy.context.active_object
volume.data.render.space = "WORLD"
volume.data.render.clipping = 0.0  # thin cloud is cloud: do not drop small values
volume.data.render.precision = "FULL"


def to_blender(v):
    """nephele world (x east, y south, z up) -> Blender (x east, y north, z up)."""
    return Vector((v[0], -v[1], v[2]))


desc = None
if scene_path:
    with open(scene_path) as f:
        desc = json.load(f)
    if desc.get("format") != "nephele.scene":
        print(f"{scene_path}: not a nephele scene file")
        sys.exit(1)
    # --vertical-exaggeration K stretches heights and vertical semi-axes by K at the same
    # extinction per km: the volume object scaled by K along z is the same field.
    volume.scale = (1.0, 1.0, desc.get("vertical_exaggeration", 1.0))
    # Cycles marches volumes in steps of one voxel by default, and takes the density at one point
    # of each step as constant over it: with nephele's flat voxels (km wide, tens of metres high)
    # that misses most of the cloud. Step by the smallest voxel side (world space) instead.
    volume.data.render.step_size = min(desc["lattice_voxel_km"]) if "lattice_voxel_km" in desc else 0.0
    if desc.get("ambient", 0) > 0:
        print("nephele volume: note: nephele's sky light (--ambient) is not reproduced (no world light); "
              "compare with --ambient 0")

# Principled Volume on the "density" grid.
material = bpy.data.materials.new("nephele clouds")
material.use_nodes = True
nodes = material.node_tree.nodes
nodes.clear()
shader = nodes.new("ShaderNodeVolumePrincipled")
if desc:
    shader.inputs["Density"].default_value = 1.0 if density_scale is None else density_scale
    albedo = desc["albedo"]
    shader.inputs["Color"].default_value = (albedo, albedo, albedo, 1.0)
    shader.inputs["Absorption Color"].default_value = (0.0, 0.0, 0.0, 1.0)  # absorption = 1 - albedo
    shader.inputs["Anisotropy"].default_value = desc["phase_g"]
else:
    # A look: the grid is extinction in 1/km (nephele export's default), so 1 is physical.
    shader.inputs["Density"].default_value = 1.0 if density_scale is None else density_scale
    shader.inputs["Color"].default_value = (1.0, 1.0, 1.0, 1.0)
shader.inputs["Density Attribute"].default_value = "density"
output = nodes.new("ShaderNodeOutputMaterial")
material.node_tree.links.new(shader.outputs["Volume"], output.inputs["Volume"])
volume.data.materials.append(material)

# The volume's bounds in world space.
corners = [volume.matrix_world @ Vector(c) for c in volume.bound_box]
lo = Vector([min(c[i] for c in corners) for i in range(3)])
hi = Vector([max(c[i] for c in corners) for i in range(3)])
centre, size = (lo + hi) / 2, (hi - lo)
print(f"nephele volume: bounds {tuple(round(v, 1) for v in lo)} .. {tuple(round(v, 1) for v in hi)} km")

sun_data = bpy.data.lights.new("sun", "SUN")
sun = bpy.data.objects.new("sun", sun_data)
scene.collection.objects.link(sun)
camera_data = bpy.data.cameras.new("camera")
camera_data.clip_start = 1e-3
camera_data.clip_end = 1e7
camera = bpy.data.objects.new("camera", camera_data)
scene.collection.objects.link(camera)
scene.camera = camera

world = bpy.data.worlds.new("sky")
world.use_nodes = True
background = world.node_tree.nodes["Background"]
scene.world = world

scene.render.engine = "CYCLES"
scene.cycles.device = "CPU"
scene.cycles.use_denoising = False  # Debian's Blender is built without OpenImageDenoise
scene.cycles.seed = seed
scene.view_settings.view_transform = "Standard"
scene.view_settings.look = "None"
scene.view_settings.exposure = 0.0
scene.view_settings.gamma = 1.0

if desc:
    cam = desc["camera"]
    width, height = cam["width"], cam["height"]
    right, up, forward = to_blender(cam["right"]), to_blender(cam["up"]), to_blender(cam["forward"])
    # Blender's camera looks down its local -Z with local +Y up and +X right.
    rot = Matrix((right, up, -forward)).transposed()
    if rot.determinant() < 0.99:
        print(f"nephele volume: camera basis is not a rotation (det {rot.determinant():.3f})")
        sys.exit(1)
    camera.matrix_world = Matrix.Translation(to_blender(cam["eye"])) @ rot.to_4x4()
    if cam["projection"] == "orthographic":
        camera_data.type = "ORTHO"
        camera_data.sensor_fit = "HORIZONTAL"
        camera_data.ortho_scale = 2.0 * cam["half_width_km"]
        if abs(cam["half_width_km"] / cam["half_height_km"] - width / height) > 1e-3 * width / height:
            print("nephele volume: the orthographic extent's aspect differs from the image's")
            sys.exit(1)
    else:
        camera_data.type = "PERSP"
        camera_data.sensor_fit = "VERTICAL"
        camera_data.sensor_height = 24.0
        camera_data.lens = camera_data.sensor_height / (2.0 * cam["tan_half_fov_y"])
    sun_dir = to_blender(desc["sun"]["direction"])
    # A Sun lamp shines along its local -Z: local +Z points toward the sun.
    sun.rotation_euler = sun_dir.to_track_quat("Z", "Y").to_euler()
    sun_data.energy = desc["sun"]["irradiance"]  # W/m^2 = irradiance, as E_sun in nephele
    sun_data.color = desc["sun"]["colour"]
    sun_data.angle = 0.0
    if desc["sun"]["irradiance"] <= 0 or sun_dir.z <= 0:
        sun.hide_render = True
    background.inputs["Color"].default_value = (0.0, 0.0, 0.0, 1.0)
    background.inputs["Strength"].default_value = 0.0
    scene.render.resolution_x, scene.render.resolution_y = width, height
    scene.cycles.samples = samples or 64
    scene.cycles.use_adaptive_sampling = False
    scene.cycles.filter_width = 0.01
    b = 128 if bounces is None else bounces
    scene.cycles.max_bounces = b
    scene.cycles.volume_bounces = b
    scene.cycles.diffuse_bounces = scene.cycles.glossy_bounces = 0
    scene.cycles.transmission_bounces = 0
    scene.cycles.transparent_max_bounces = 1024  # crossing the volume's bounding mesh is a transparent bounce
    scene.cycles.sample_clamp_direct = scene.cycles.sample_clamp_indirect = 0.0
    scene.cycles.caustics_reflective = scene.cycles.caustics_refractive = True
    scene.cycles.blur_glossy = 0.0
    scene.cycles.volume_step_rate = 1.0
    scene.cycles.volume_max_steps = 16384
    print(f"nephele volume: {cam['projection']} camera {width}x{height}, sun {tuple(round(v, 4) for v in sun_dir)}, "
          f"density scale {shader.inputs['Density'].default_value:g}, albedo {desc['albedo']:g}, g {desc['phase_g']:g}, "
          f"{scene.cycles.samples} samples, {b} volume bounces")
else:
    sun_data.energy = 4.0
    sun.rotation_euler = (0.9, 0.0, 0.8)
    distance = max(size.x, size.y) * 1.1
    camera.location = centre + Vector((0.0, -distance * 0.82, distance * 0.57))
    direction = centre - camera.location
    camera.rotation_euler = direction.to_track_quat("-Z", "Y").to_euler()
    background.inputs["Color"].default_value = (0.02, 0.03, 0.06, 1.0)
    scene.cycles.samples = samples or 8
    scene.render.resolution_x, scene.render.resolution_y = 320, 180
    if bounces is not None:
        scene.cycles.max_bounces = scene.cycles.volume_bounces = bounces

scene.render.resolution_percentage = 100
if out_path.lower().endswith(".exr"):
    scene.render.image_settings.file_format = "OPEN_EXR"
    scene.render.image_settings.color_depth = "32"
    scene.render.image_settings.exr_codec = "ZIP"
else:
    scene.render.image_settings.file_format = "PNG"


def render(path):
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True)
    image = bpy.data.images.load(path)
    pixels = list(image.pixels)
    return sum(pixels[0::4]) / (len(pixels) / 4)


with_clouds = render(out_path)
print(f"nephele volume: mean red with clouds {with_clouds:.4f}")
if check:
    volume.hide_render = True
    without = render(out_path + ".empty.png")
    print(f"nephele volume: mean red without clouds {without:.4f}")
    if with_clouds < without + 0.01:
        print("nephele volume: FAIL: the clouds do not show in the render")
        sys.exit(1)
    print("nephele volume: the clouds show in the render")
