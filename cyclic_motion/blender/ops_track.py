"""The Track operator (Video Sequencer and 3D Viewport panels)."""

import time

import bpy
from bpy.props import BoolProperty, IntProperty, PointerProperty, StringProperty

from ..core.errors import CyclicMotionError
from .tracking import bake_result, check_settings, track_steps


def _is_armature(self, obj):
    return obj.type == "ARMATURE"


def _is_camera(self, obj):
    return obj.type == "CAMERA"


class CyclicMotionTrackSettings(bpy.types.PropertyGroup):
    """What to track and how (Scene > cyclic_motion_track)."""

    strip: StringProperty(name="Strip", description="Movie or image-sequence strip of the footage")
    armature: PointerProperty(name="Armature", type=bpy.types.Object, poll=_is_armature,
                              description="Armature with a learned model, posed over the strip's first frame")
    camera: PointerProperty(name="Camera", type=bpy.types.Object, poll=_is_camera,
                            description="Camera of the footage (default: the scene camera)")
    frames: IntProperty(name="Frames", default=0, min=0, description="Frames to track from the strip's start (0: all)")
    particles: IntProperty(name="Particles", default=10000, min=1, max=1000000)
    seed: IntProperty(name="Seed", default=0, min=0)
    overlay: BoolProperty(name="Overlay", default=True, description="Add the tracked body drawn over the footage as a strip")
    keep_partial: BoolProperty(name="Keep Partial", default=True,
                               description="On cancel, bake the frames done as a '(partial)' action")


class CYCLIC_MOTION_OT_track(bpy.types.Operator):
    """Track the walker of a strip with the particle filter; bake the posterior mean as a new action"""

    bl_idname = "cyclic_motion.track"
    bl_label = "Track"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        state = {}
        try:
            message = ""
            for fraction, message in track_steps(context, context.scene.cyclic_motion_track, state):
                print(f"cyclic_motion track: {100 * fraction:5.1f}% {message}")
        except CyclicMotionError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        self.report({"INFO"}, message)
        return {"FINISHED"}

    def invoke(self, context, event):
        try:
            check_settings(context, context.scene.cyclic_motion_track)
        except CyclicMotionError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        self._state = {}
        self._steps = track_steps(context, context.scene.cyclic_motion_track, self._state)
        wm = context.window_manager
        wm.progress_begin(0, 100)
        self._timer = wm.event_timer_add(0.01, window=context.window)
        wm.modal_handler_add(self)
        return {"RUNNING_MODAL"}

    def _end(self, context):
        context.window_manager.event_timer_remove(self._timer)
        context.window_manager.progress_end()
        context.workspace.status_text_set(None)

    def modal(self, context, event):
        if event.type == "ESC":
            self._steps.close()
            self._end(context)
            pf = self._state.get("filter")
            result = pf.partial_result() if pf is not None else None
            if result is not None and context.scene.cyclic_motion_track.keep_partial:
                action = bake_result(context, self._state, result, partial=True)
                self.report({"WARNING"}, f"Tracking cancelled: {len(result['spread'])} frames kept as '{action.name}'")
            else:
                self.report({"WARNING"}, "Tracking cancelled; nothing was changed")
            return {"CANCELLED"}
        if event.type != "TIMER":
            return {"PASS_THROUGH"}
        tic = time.perf_counter()
        try:
            # A few filter steps per tick keep the UI responsive without slowing the job.
            while time.perf_counter() - tic < 0.05:
                fraction, message = next(self._steps)
                context.window_manager.progress_update(int(100 * fraction))
                context.workspace.status_text_set(f"Tracking: {message}  (Esc to cancel)")
                if fraction >= 1.0:
                    self._end(context)
                    self.report({"INFO"}, message)
                    return {"FINISHED"}
        except StopIteration:
            self._end(context)
            return {"FINISHED"}
        except CyclicMotionError as exc:
            self._end(context)
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        return {"RUNNING_MODAL"}


class _TrackPanel:
    bl_label = "Track"
    bl_region_type = "UI"
    bl_category = "Cyclic Motion"

    def draw(self, context):
        s = context.scene.cyclic_motion_track
        layout = self.layout
        ed = context.scene.sequence_editor
        if ed is not None:
            layout.prop_search(s, "strip", ed, "strips_all", icon="SEQUENCE")
        else:
            layout.label(text="Add the footage to the Video Sequencer")
        layout.prop(s, "armature")
        layout.prop(s, "camera")
        col = layout.column(align=True)
        col.prop(s, "frames")
        col.prop(s, "particles")
        col.prop(s, "seed")
        layout.prop(s, "overlay")
        layout.prop(s, "keep_partial")
        layout.label(text="Pose the armature over the strip's first frame:")
        layout.operator("cyclic_motion.track", icon="TRACKING")


class CYCLIC_MOTION_PT_track_sequencer(_TrackPanel, bpy.types.Panel):
    bl_idname = "CYCLIC_MOTION_PT_track_sequencer"
    bl_space_type = "SEQUENCE_EDITOR"


class CYCLIC_MOTION_PT_track_view3d(_TrackPanel, bpy.types.Panel):
    bl_idname = "CYCLIC_MOTION_PT_track_view3d"
    bl_space_type = "VIEW_3D"
    bl_parent_id = "CYCLIC_MOTION_PT_main"


classes = (CyclicMotionTrackSettings, CYCLIC_MOTION_OT_track, CYCLIC_MOTION_PT_track_sequencer,
           CYCLIC_MOTION_PT_track_view3d)


def register_properties():
    bpy.types.Scene.cyclic_motion_track = PointerProperty(type=CyclicMotionTrackSettings)


def unregister_properties():
    del bpy.types.Scene.cyclic_motion_track
