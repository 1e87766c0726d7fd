"""Run inside Blender's Python (bpy): import a file, dump every bone head per frame.

Usage: python bone_heads.py IN.(bvh|usd*|glb|gltf|fbx) OUT.npz [SCENE_FPS] [UP]
Positions are in the file's units with the importer's default axis conversion
(Y-up file -> Blender Z-up: x, y, z -> x, -z, y); UP=Z imports a Z-up BVH as it is (the
importer's up-axis setting for such files).
"""

import sys

import bpy
import numpy as np


def main(src: str, dst: str, fps: str | None = None, up: str | None = None) -> None:
    bpy.ops.wm.read_factory_settings(use_empty=True)
    if fps:  # glTF keys are placed on the scene's frame rate
        bpy.context.scene.render.fps = int(round(float(fps)))
        bpy.context.scene.render.fps_base = round(float(fps)) / float(fps)
    ext = src.lower().rsplit(".", 1)[-1]
    if ext == "bvh":
        axes = {"axis_forward": "Y", "axis_up": "Z"} if up == "Z" else {}
        bpy.ops.import_anim.bvh(
            filepath=src,
            global_scale=1.0,
            use_fps_scale=False,
            update_scene_fps=True,
            update_scene_duration=True,
            **axes,
        )
    elif ext == "fbx":  # Blender's own FBX importer, its defaults (metres: UnitScaleFactor)
        bpy.ops.import_scene.fbx(filepath=src)
        action = bpy.data.actions[0] if bpy.data.actions else None
        if action is not None:
            start, end = action.frame_range
            bpy.context.scene.frame_start, bpy.context.scene.frame_end = int(start), int(end)
        else:
            bpy.context.scene.frame_start = bpy.context.scene.frame_end = 0
    elif ext.startswith("usd"):
        bpy.ops.wm.usd_import(filepath=src, set_frame_range=True)
    else:
        bpy.ops.import_scene.gltf(filepath=src)
        action = bpy.data.actions[0] if bpy.data.actions else None
        if action is not None:
            start, end = action.frame_range
            bpy.context.scene.frame_start, bpy.context.scene.frame_end = int(start), int(end)
    arm = next(o for o in bpy.context.scene.objects if o.type == "ARMATURE")
    scene = bpy.context.scene
    names = [b.name for b in arm.pose.bones]
    frames = range(scene.frame_start, scene.frame_end + 1)
    heads = np.zeros((len(frames), len(names), 3))
    for i, f in enumerate(frames):
        scene.frame_set(f)
        for j, pb in enumerate(arm.pose.bones):
            heads[i, j] = arm.matrix_world @ pb.head
    np.savez(dst, heads=heads, names=np.array(names), fps=scene.render.fps / scene.render.fps_base)


if __name__ == "__main__":
    main(*sys.argv[1:5])
