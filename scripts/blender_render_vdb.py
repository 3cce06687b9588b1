# Opens a nephele OpenVDB export in Blender and renders it with Cycles.
#
#   blender -b --factory-startup --python scripts/blender_render_vdb.py -- CLOUDS.vdb OUT.png [--check]
#
# The volume is in kilometres (1 Blender unit = 1 km; x east, y north, z up). Its grid
# "density" drives a Principled Volume; a sun and a camera looking down at 35 degrees are added.
# With --check the scene is rendered a second time without the volume and the script exits 1
# unless the clouds change the picture (used by nephele's tests).
import sys

import bpy
from mathutils import Vector

argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
if len(argv) < 2:
    print("usage: blender -b --factory-startup --python blender_render_vdb.py -- CLOUDS.vdb OUT.png [--check]")
    sys.exit(2)
vdb_path, out_path, check = argv[0], argv[1], "--check" in argv

bpy.ops.wm.read_factory_settings(use_empty=True)
scene = bpy.context.scene
bpy.ops.object.volume_import(filepath=vdb_path, align="WORLD", location=(0, 0, 0))
volume = bpy.context.active_object

# Principled Volume on the "density" grid.
material = bpy.data.materials.new("nephele clouds")
material.use_nodes = True
nodes = material.node_tree.nodes
nodes.clear()
shader = nodes.new("ShaderNodeVolumePrincipled")
shader.inputs["Density"].default_value = 20.0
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
sun_data.energy = 4.0
sun = bpy.data.objects.new("sun", sun_data)
sun.rotation_euler = (0.9, 0.0, 0.8)
scene.collection.objects.link(sun)

camera_data = bpy.data.cameras.new("camera")
camera_data.clip_end = 1e6
camera = bpy.data.objects.new("camera", camera_data)
distance = max(size.x, size.y) * 1.1
camera.location = centre + Vector((0.0, -distance * 0.82, distance * 0.57))
direction = centre - camera.location
camera.rotation_euler = direction.to_track_quat("-Z", "Y").to_euler()
scene.collection.objects.link(camera)
scene.camera = camera

world = bpy.data.worlds.new("sky")
world.use_nodes = True
world.node_tree.nodes["Background"].inputs["Color"].default_value = (0.02, 0.03, 0.06, 1.0)
scene.world = world

scene.render.engine = "CYCLES"
scene.cycles.device = "CPU"
scene.cycles.samples = 8
scene.cycles.use_denoising = False  # Debian's Blender is built without OpenImageDenoise
scene.render.resolution_x, scene.render.resolution_y = 320, 180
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
