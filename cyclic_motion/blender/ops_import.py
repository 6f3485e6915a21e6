"""The Import Mocap operator (File > Import and the Cyclic Motion panel)."""

import bpy
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty, StringProperty
from bpy_extras.io_utils import ImportHelper

from ..core.bone_maps import load_bone_map, presets
from ..core.bvh import UNITS
from ..core.errors import CyclicMotionError
from .mocap_import import import_mocap

_PRESETS = presets()
_MAP_ITEMS = [("AUTO", "Detect", "Pick the preset that matches most bone names")] + [
    (key, bm.name, bm.description) for key, bm in _PRESETS.items()
] + [("FILE", "From File", "A bone-map JSON file")]
_UNIT_ITEMS = [("AUTO", "Detect", "From the skeleton's rest height (a human is about 1.7 m)")] + [
    (u.upper(), u, f"{s:g} m per file unit") for u, s in UNITS.items()
] + [("CUSTOM", "Custom", "Metres per file unit set below")]


def _bone_map(choice, path):
    if choice == "AUTO":
        return None
    if choice == "FILE":
        return load_bone_map(bpy.path.abspath(path))
    return _PRESETS[choice]


class CYCLIC_MOTION_OT_import_mocap(bpy.types.Operator, ImportHelper):
    """Import a BVH or NPZ motion onto a new armature or retarget it onto the active one"""

    bl_idname = "cyclic_motion.import_mocap"
    bl_label = "Import Mocap"
    bl_options = {"REGISTER", "UNDO", "PRESET"}

    filename_ext = ".bvh"
    filter_glob: StringProperty(default="*.bvh;*.npz", options={"HIDDEN"})
    target: EnumProperty(
        name="Target",
        items=[("NEW", "New Armature", "Build an armature from the file's skeleton"),
               ("ACTIVE", "Active Armature", "Retarget onto the active armature by bone names")],
        default="NEW",
    )
    source_map: EnumProperty(name="File Bones", items=_MAP_ITEMS, default="AUTO",
                             description="Bone names of the file")
    source_map_file: StringProperty(name="File Bone Map", subtype="FILE_PATH")
    target_map: EnumProperty(name="Armature Bones", items=_MAP_ITEMS, default="AUTO",
                             description="Bone names of the target armature")
    target_map_file: StringProperty(name="Armature Bone Map", subtype="FILE_PATH")
    frame_start: IntProperty(name="Start Frame", default=1, description="Scene frame of the first motion frame")
    fps_mode: EnumProperty(
        name="Frame Rate",
        items=[("KEEP", "Keep", "One key per file frame; the scene's fps is unchanged"),
               ("SCENE", "Set Scene FPS", "One key per file frame and set the scene's fps to the file's"),
               ("RESAMPLE", "Resample", "Resample the motion to the scene's fps")],
        default="KEEP",
    )
    trim: BoolProperty(name="Trim Calibration Frames", default=True,
                       description="Drop T-pose and all-zero frames at the start and end (detected)")
    units: EnumProperty(name="Units", items=_UNIT_ITEMS, default="AUTO")
    custom_scale: FloatProperty(name="Scale", default=1.0, min=1e-6, description="Metres per file unit")
    align_rest: BoolProperty(name="Match Rest Directions", default=True,
                             description="Compensate different rest poses (A-pose vs T-pose) as well as rolls")
    scale_root: BoolProperty(name="Scale Root Motion", default=True,
                             description="Scale the root's height by the ratio of leg heights and its travel by the ratio of leg lengths")

    def draw(self, context):
        layout = self.layout
        layout.prop(self, "target")
        if self.target == "ACTIVE":
            layout.prop(self, "source_map")
            if self.source_map == "FILE":
                layout.prop(self, "source_map_file")
            layout.prop(self, "target_map")
            if self.target_map == "FILE":
                layout.prop(self, "target_map_file")
            layout.prop(self, "align_rest")
            layout.prop(self, "scale_root")
        layout.prop(self, "frame_start")
        layout.prop(self, "fps_mode")
        layout.prop(self, "trim")
        layout.prop(self, "units")
        if self.units == "CUSTOM":
            layout.prop(self, "custom_scale")

    def execute(self, context):
        scale = None
        if self.units == "CUSTOM":
            scale = self.custom_scale
        elif self.units != "AUTO":
            scale = UNITS[self.units.lower()]
        try:
            obj, action, summary = import_mocap(
                context, bpy.path.abspath(self.filepath), target=self.target,
                source_map=_bone_map(self.source_map, self.source_map_file),
                target_map=_bone_map(self.target_map, self.target_map_file),
                frame_start=self.frame_start, fps_mode=self.fps_mode, trim=self.trim, scale=scale,
                align_rest=self.align_rest, scale_root=self.scale_root)
        except CyclicMotionError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        self.report({"INFO"}, summary)
        return {"FINISHED"}


def menu_import(self, context):
    self.layout.operator(CYCLIC_MOTION_OT_import_mocap.bl_idname, text="Mocap for Cyclic Motion (.bvh, .npz)")


classes = (CYCLIC_MOTION_OT_import_mocap,)
