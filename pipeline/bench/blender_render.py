"""Run by a Python that has bpy (Blender as a module), never imported by furpipe: Blender's USD
importer loads an asset, and Cycles renders it on the CPU from furpipe preview's default angles
(azimuth, elevation 15) framing the skin. Prints {"coverage": share of pixels with alpha > 0.5,
"objects": meshes imported}.

    python blender_render.py ASSET.usda OUT.png SIZE [AZIMUTH]
"""
import json
import math
import sys

import bpy
import mathutils
import numpy as np

asset, out, size = sys.argv[1], sys.argv[2], int(sys.argv[3])
az, el = (float(sys.argv[4]) if len(sys.argv) > 4 else 35.0), 15.0
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.wm.usd_import(filepath=asset)
objs = [o for o in bpy.context.scene.objects if o.type == "MESH"]
skin = [o for o in objs if "_shell_" not in o.name]
pts = np.array([list(o.matrix_world @ mathutils.Vector(c)) for o in skin for c in o.bound_box])
lo, hi = pts.min(0), pts.max(0)
c = (lo + hi) / 2
fov = math.radians(30.0)
radius = np.linalg.norm(hi - lo) / 2 * 1.15
dist = radius / math.sin(fov / 2)
up = np.array([0, 0, 1.0]); off = np.array([0, -1.0, 0]) * dist
def rot(v, k, a):
    k = k / np.linalg.norm(k)
    return v * math.cos(a) + np.cross(k, v) * math.sin(a) + k * np.dot(k, v) * (1 - math.cos(a))
off = rot(off, up, math.radians(az)); off = rot(off, np.cross(off, up), math.radians(el))
scene = bpy.context.scene
cam = bpy.data.objects.new("cam", bpy.data.cameras.new("cam")); scene.collection.objects.link(cam)
cam.data.angle = fov; cam.data.sensor_fit = "VERTICAL"
cam.location = mathutils.Vector(c + off)
cam.rotation_euler = (mathutils.Vector(c) - cam.location).to_track_quat("-Z", "Y").to_euler()
cam.data.clip_start = dist * 0.05; cam.data.clip_end = dist * 4
scene.camera = cam
sun = bpy.data.objects.new("sun", bpy.data.lights.new("sun", "SUN")); scene.collection.objects.link(sun)
sun.data.energy = 3.0; sun.rotation_euler = (math.radians(40), 0, math.radians(30))
scene.world = bpy.data.worlds.new("w"); scene.world.use_nodes = True
scene.world.node_tree.nodes["Background"].inputs[1].default_value = 0.3
scene.render.engine = "CYCLES"; scene.cycles.device = "CPU"; scene.cycles.samples = 16
scene.cycles.use_denoising = False
scene.render.film_transparent = True
scene.render.resolution_x = scene.render.resolution_y = size; scene.render.resolution_percentage = 100
scene.render.image_settings.file_format = "PNG"; scene.render.image_settings.color_mode = "RGBA"
scene.render.filepath = out
bpy.ops.render.render(write_still=True)
img = bpy.data.images.load(out)
px = np.array(img.pixels[:]).reshape(size, size, 4)
print(json.dumps({"coverage": float((px[..., 3] > 0.5).mean()), "objects": len(objs)}))
