"""The Render Footage operator and its sub-panel of the Cyclic Motion panel.

The operator builds the footage scene as a new scene, renders it, saves it on
its own as ``scene.blend`` in the output directory and removes everything it
made: the open file is left as it was, so it pushes no undo step.

From the UI it runs modally over :func:`~cyclic_motion.blender.footage.footage_job`
(progress in the status bar, ESC cancels and removes what it wrote); called
from Python (or in background mode) ``execute`` runs the same job to the end.
"""

import bpy
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty, StringProperty

from ..core.errors import CyclicMotionError
from .footage import FootageOptions, footage_job, render_footage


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
    body: EnumProperty(name="Body", default="cylinders", items=[
        ("cylinders", "Cylinders", "The tracker's own body model"),
        ("casual", "Casual", "Skinned: loose shirt, wide trousers, shoes, hair"),
        ("dress", "Dress", "Skinned: short-sleeved dress with a skirt, shoes, long hair"),
        ("coat", "Coat", "Skinned: padded coat to above the knee, trousers, boots, knitted hat")])
    scale: FloatProperty(name="Scale", default=1.0, min=0.9, max=1.1,
                         description="The person's size relative to the file's skeleton (truth.npz keeps the file's)")
    proportion_jitter: FloatProperty(name="Proportion Jitter", default=0.0, min=0.0, max=0.15,
                                     description="Segment lengths drawn in [1 - j, 1 + j] from the seed")
    shadows: BoolProperty(name="Shadows", default=False, description="Cast shadows on the floor")
    directional_light: BoolProperty(name="Directional Light", default=False,
                                    description="Light from the azimuth and elevation below (else frontal studio light)")
    light_azimuth: FloatProperty(name="Light Azimuth", default=60.0,
                                 description="Degrees counter-clockwise from the camera's side (0: frontal)")
    light_elevation: FloatProperty(name="Light Elevation", default=50.0, min=1.0, max=90.0)
    overwrite: BoolProperty(name="Overwrite", default=False, description="Replace a non-empty output directory")

    _job = None
    _timer = None

    def invoke(self, context, event):
        self._interactive = True
        return context.window_manager.invoke_props_dialog(self, width=360)

    def _options(self):
        return FootageOptions(
            fps=self.fps, resolution=(self.width, self.height), frames=self.frames or None, start=self.start,
            seed=self.seed, azimuth=None if self.auto_camera else self.azimuth,
            distance=None if self.auto_camera else self.distance, engine=self.engine, format=self.media,
            occluders=self.occluders, noise=self.noise, overwrite=self.overwrite, body=self.body, scale=self.scale,
            proportion_jitter=self.proportion_jitter, shadows=self.shadows,
            light_azimuth=self.light_azimuth if self.directional_light else None,
            light_elevation=self.light_elevation)

    def _paths(self):
        return bpy.path.abspath(self.mocap), bpy.path.abspath(self.output)

    def _done(self, info):
        self.report({"INFO"}, f"Rendered {info['frames']} frames to {info['out']} in {info['seconds_total']:.0f} s")
        return {"FINISHED"}

    def execute(self, context):
        if getattr(self, "_interactive", False) and context.window is not None and not bpy.app.background:
            return self._start_modal(context)
        try:
            info = render_footage(*self._paths(), self._options(), log=lambda m: self.report({"INFO"}, m))
        except CyclicMotionError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        return self._done(info)

    def _start_modal(self, context):
        self._job = footage_job(*self._paths(), self._options())
        wm = context.window_manager
        self._timer = wm.event_timer_add(0.05, window=context.window)
        wm.progress_begin(0, 1)
        wm.modal_handler_add(self)
        return {"RUNNING_MODAL"}

    def _stop(self, context):
        wm = context.window_manager
        wm.progress_end()
        wm.event_timer_remove(self._timer)
        if context.workspace is not None:
            context.workspace.status_text_set(None)
        self._job = None

    def modal(self, context, event):
        if event.type == "ESC":
            self._job.close()  # the job removes its staging directory and data
            self._stop(context)
            self.report({"WARNING"}, "Render Footage cancelled; nothing was written")
            return {"CANCELLED"}
        if event.type != "TIMER":
            return {"PASS_THROUGH"}
        try:
            done, total, message = next(self._job)
        except StopIteration as stop:
            self._stop(context)
            return self._done(stop.value)
        except CyclicMotionError as exc:
            self._stop(context)
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        context.window_manager.progress_update(done / max(total, 1))
        if context.workspace is not None:
            context.workspace.status_text_set(message)
        return {"RUNNING_MODAL"}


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
