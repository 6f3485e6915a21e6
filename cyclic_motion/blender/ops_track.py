"""The Track operator (Video Sequencer and 3D Viewport panels)."""

import bpy
from bpy.props import BoolProperty, FloatProperty, IntProperty, PointerProperty, StringProperty

from ..tracking.options import TrackerOptions
from .modal_job import ModalJob
from .option_props import option_properties
from .tracking import bake_result, check_settings, find_steps, track_steps


def _is_armature(self, obj):
    return obj.type == "ARMATURE"


def _is_camera(self, obj):
    return obj.type == "CAMERA"


class CyclicMotionTrackSettings(bpy.types.PropertyGroup):
    """What to track and how (Scene > cyclic_motion_track); the tracker's settings are TrackerOptions' fields."""

    strip: StringProperty(name="Strip", description="Movie or image-sequence strip of the footage")
    armature: PointerProperty(name="Armature", type=bpy.types.Object, poll=_is_armature,
                              description="Armature with a learned model, posed over the strip's first frame")
    camera: PointerProperty(name="Camera", type=bpy.types.Object, poll=_is_camera,
                            description="Camera of the footage (default: the scene camera)")
    frames: IntProperty(name="Frames", default=0, min=0, description="Frames to track from the strip's start (0: all)")
    overlay: BoolProperty(name="Overlay", default=True, description="Add the tracked body drawn over the footage as a strip")
    keep_partial: BoolProperty(name="Keep Partial", default=True,
                               description="On cancel, bake the frames done as a '(partial)' action")
    find_walker: BoolProperty(name="Find Walker", default=True,
                              description="Start from the walker found in the first frames (its place on the floor, "
                                          "heading, phase and size); off: from the armature's pose at the strip's "
                                          "first frame")
    floor: FloatProperty(name="Floor", default=0.0, unit="LENGTH", subtype="DISTANCE",
                         description="World Z of the floor the walker walks on (Find Walker stands the walker on it)")


# The tracker's own settings, derived from its options (one source of defaults).
CyclicMotionTrackSettings.__annotations__.update(option_properties(TrackerOptions))


class _StripJob(ModalJob):
    """A job on the Track settings' strip: ``steps(context, settings, state)`` is its generator."""

    bl_options = {"REGISTER", "UNDO"}

    def validate(self, context):
        check_settings(context, context.scene.cyclic_motion_track)

    def job(self, context):
        self._state = {}
        return type(self).steps(context, context.scene.cyclic_motion_track, self._state)


class CYCLIC_MOTION_OT_track(_StripJob, bpy.types.Operator):
    """Track the walker of a strip with the particle filter; bake the posterior mean as a new action"""

    bl_idname = "cyclic_motion.track"
    bl_label = "Track"
    label = "Tracking"
    steps = staticmethod(track_steps)

    def cancelled(self, context):
        tracker = self._state.get("tracker")
        result = tracker.result() if tracker is not None and tracker.frame > 0 else None
        if result is not None and context.scene.cyclic_motion_track.keep_partial:
            action = bake_result(context, self._state, result, partial=True)
            return f"cancelled: {len(result['spread'])} frames kept as '{action.name}'"
        return "cancelled; nothing was changed"


class CYCLIC_MOTION_OT_find_walker(_StripJob, bpy.types.Operator):
    """Find the walker in the strip's first frames and pose the armature there (a new action), to look at and correct"""

    bl_idname = "cyclic_motion.find_walker"
    bl_label = "Find Walker"
    label = "Finding the walker"
    steps = staticmethod(find_steps)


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
        terms = layout.column(heading="Terms", align=True)
        for name in ("ground", "gait", "silhouette", "feet_row", "head_row", "scale"):
            terms.prop(s, name)
        more = layout.column(align=True)
        for name in ("baseline", "temper", "n_points", "threads", "refind"):
            more.prop(s, name)
        layout.prop(s, "overlay")
        layout.prop(s, "keep_partial")
        layout.prop(s, "floor")
        # What the body model lacks of the person: hair above its head, and the feet's hover over the floor.
        body = layout.column(heading="Person", align=True)
        body.prop(s, "hair")
        body.prop(s, "ground_clearance")
        layout.operator("cyclic_motion.find_walker", icon="VIEWZOOM")
        layout.prop(s, "find_walker")
        if not s.find_walker:
            layout.label(text="Pose the armature over the strip's first frame:")
        layout.operator("cyclic_motion.track", icon="TRACKING")


class CYCLIC_MOTION_PT_track_sequencer(_TrackPanel, bpy.types.Panel):
    bl_idname = "CYCLIC_MOTION_PT_track_sequencer"
    bl_space_type = "SEQUENCE_EDITOR"


class CYCLIC_MOTION_PT_track_view3d(_TrackPanel, bpy.types.Panel):
    bl_idname = "CYCLIC_MOTION_PT_track_view3d"
    bl_space_type = "VIEW_3D"
    bl_parent_id = "CYCLIC_MOTION_PT_main"


classes = (CyclicMotionTrackSettings, CYCLIC_MOTION_OT_track, CYCLIC_MOTION_OT_find_walker,
           CYCLIC_MOTION_PT_track_sequencer,
           CYCLIC_MOTION_PT_track_view3d)


def register_properties():
    bpy.types.Scene.cyclic_motion_track = PointerProperty(type=CyclicMotionTrackSettings)


def unregister_properties():
    del bpy.types.Scene.cyclic_motion_track
