import bpy

settings = bpy.context.scene.mimic
settings.method = "nicp"
settings.subdivisions = 1
