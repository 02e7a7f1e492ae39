import bpy

settings = bpy.context.scene.mimic
settings.method = "model"
settings.subdivisions = 2
