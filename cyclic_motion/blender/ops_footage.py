"""The Render Footage operator and its sub-panel of the Cyclic Motion panel.

The operator builds the footage scene as a new scene, renders it, saves it on
its own as ``scene.blend`` in the output directory and removes everything it
made: the open file is left as it was, so it pushes no undo step.
"""

import bpy
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty, StringProperty

from ..core.errors import CyclicMotionError
from .footage import FootageOptions, render_footage


class CYCLIC_MOTION_OT_render_footage(bpy.types.Operator):
    """Render synthetic footage of a mocap walk with ground truth (a new scene.blend; this file is unchanged)"""

    bl_idname = "cyclic_motion.render_footage"
    bl_label = "Render Footage"
    bl_options = {"REGISTER"}

    mocap: StringProperty(name="Mocap", subtype="FILE_PATH", description="BVH file driving the walker")
    output: StringProperty(name="Output", subtype="DIR_PATH",
                           description="New (or empty) directory for footage, truth.npz and scene.blend")
    fps: FloatProperty(name="FPS", default=30.0, min=1.0, max=240.0)
    width: IntProperty(name="Width", default=640, min=16, max=4096)
    height: IntProperty(name="Height", default=480, min=16, max=4096)
    frames: IntProperty(name="Frames", default=0, min=0, description="0: all frames from the start")
    start: IntProperty(name="Start", default=0, min=0, description="First frame, at the footage fps")
    seed: IntProperty(name="Seed", default=0, min=0, description="Textures, clutter, occluders, noise")
    auto_camera: BoolProperty(name="Frame Automatically", default=True,
                              description="Choose azimuth and distance from the walk's trajectory")
    azimuth: FloatProperty(name="Azimuth", default=90.0, description="Degrees from the walking direction")
    distance: FloatProperty(name="Distance", default=6.0, min=0.5, unit="LENGTH")
    engine: EnumProperty(name="Engine", items=[("workbench", "Workbench", "Fast, textured"),
                                               ("cycles", "Cycles", "Path traced, slower")], default="workbench")
    media: EnumProperty(name="Format", items=[("mp4", "Movie (mp4)", ""), ("png", "PNG Frames", "")], default="mp4")
    occluders: IntProperty(name="Occluders", default=0, min=0, max=20)
    noise: FloatProperty(name="Noise", default=0.0, min=0.0, max=64.0, description="Gaussian, 8-bit grey levels")
    overwrite: BoolProperty(name="Overwrite", default=False, description="Replace a non-empty output directory")

    def invoke(self, context, event):
        return context.window_manager.invoke_props_dialog(self, width=360)

    def execute(self, context):
        opts = FootageOptions(
            fps=self.fps, resolution=(self.width, self.height), frames=self.frames or None, start=self.start,
            seed=self.seed, azimuth=None if self.auto_camera else self.azimuth,
            distance=None if self.auto_camera else self.distance, engine=self.engine, format=self.media,
            occluders=self.occluders, noise=self.noise, overwrite=self.overwrite)
        try:
            info = render_footage(bpy.path.abspath(self.mocap), bpy.path.abspath(self.output), opts,
                                  log=lambda m: self.report({"INFO"}, m))
        except CyclicMotionError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        self.report({"INFO"}, f"Rendered {info['frames']} frames to {info['out']} in {info['seconds_total']:.0f} s")
        return {"FINISHED"}


class CYCLIC_MOTION_PT_footage(bpy.types.Panel):
    """Synthetic test footage"""

    bl_label = "Synthetic Footage"
    bl_idname = "CYCLIC_MOTION_PT_footage"
    bl_parent_id = "CYCLIC_MOTION_PT_main"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Cyclic Motion"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        self.layout.operator(CYCLIC_MOTION_OT_render_footage.bl_idname, icon="RENDER_ANIMATION")


classes = (CYCLIC_MOTION_OT_render_footage, CYCLIC_MOTION_PT_footage)
