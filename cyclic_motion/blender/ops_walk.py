"""Operators an animator uses on motions: bake an eigen-walk, retarget, fill gaps, edit the action list."""

import bpy
import numpy as np
from bpy.props import EnumProperty, StringProperty

from ..core.bone_maps import BoneMap, correspondence, detect_bone_map, save_bone_map
from ..core.errors import CyclicMotionError, RetargetError
from .action_io import action_to_sequence, keys_fps
from .actions import channelbag_of
from .eigenwalk import add_cycles, bake, cached_model
from .foot_locking import lock_action, wants_lock
from .mocap_import import key_sequence
from .model_store import has_model
from .ops_import import _MAP_ITEMS, _bone_map
from .properties import FOOT_LOCK_ITEMS


def _armature(context):
    obj = context.view_layer.objects.active
    if obj is None or obj.type != "ARMATURE":
        raise CyclicMotionError("make an armature active")
    return obj


def _check_model_fits(obj, model):
    bones = set(obj.data.bones.keys())
    model_bones = {c.rpartition(":")[0] for c in model.channels_}
    if model.skeleton_ is None and not model_bones <= bones:
        raise RetargetError(f"the bones of {obj.name!r} do not match the model (missing {sorted(model_bones - bones)[:4]})")
    if model.skeleton_ is not None:
        correspondence(model.skeleton_.names, list(bones))  # raises when nothing matches


class CYCLIC_MOTION_OT_bake_eigenwalk(bpy.types.Operator):
    """Bake the eigen-walk of the sliders as a new cyclic action (one cycle with a Cycles modifier)"""

    bl_idname = "cyclic_motion.bake_eigenwalk"
    bl_label = "Bake Eigen-walk"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        try:
            obj = _armature(context)
            if not has_model(obj):
                raise CyclicMotionError(f"{obj.name!r} holds no model: learn one or import a model file")
            _check_model_fits(obj, cached_model(obj))
            action = bake(context, obj)
        except CyclicMotionError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        self.report({"INFO"}, f"Baked '{action.name}'")
        return {"FINISHED"}


class CYCLIC_MOTION_OT_retarget(bpy.types.Operator):
    """Retarget the action of the selected armature onto the active armature (a new action; both rigs' actions are kept)"""

    bl_idname = "cyclic_motion.retarget"
    bl_label = "Retarget Action"
    bl_options = {"REGISTER", "UNDO"}

    source_map: EnumProperty(name="Source Bones", items=_MAP_ITEMS, default="AUTO")
    source_map_file: StringProperty(name="Source Bone Map", subtype="FILE_PATH")
    target_map: EnumProperty(name="Target Bones", items=_MAP_ITEMS, default="AUTO")
    target_map_file: StringProperty(name="Target Bone Map", subtype="FILE_PATH")
    foot_lock: EnumProperty(name="Foot Lock", items=FOOT_LOCK_ITEMS, default="AUTO",
                            description="Pin the stance foot with a hip-knee-ankle IK (changed keys typed 'Generated')")

    def execute(self, context):
        try:
            target = _armature(context)
            sources = [o for o in context.selected_objects if o.type == "ARMATURE" and o != target]
            if len(sources) != 1:
                raise CyclicMotionError("select the source armature, then make the target armature active")
            source = sources[0]
            bag = channelbag_of(source)
            seq, frames = action_to_sequence(source, keys_fps(source.animation_data.action, context.scene))
            lock = wants_lock(self.foot_lock, target, seq.skeleton)
            gaps = np.isnan(seq.angles).any() or np.isnan(seq.root_position).any()
            if lock and gaps:
                # checked before anything is keyed, so a refusal changes nothing
                if self.foot_lock == "ON":
                    raise CyclicMotionError(f"action '{source.animation_data.action.name}' has missing keys: "
                                            "fill the gaps before locking the feet")
                self.report({"WARNING"}, "Feet not locked: the action has missing keys (fill the gaps first)")
                lock = False
            _, action, n, total = key_sequence(
                context, seq, target, f"{source.animation_data.action.name} on {target.name}",
                source_map=_bone_map(self.source_map, self.source_map_file),
                target_map=_bone_map(self.target_map, self.target_map_file), frame_start=int(frames[0]))
            cyclic = bag is not None and any(m.type == "CYCLES" for fc in bag.fcurves for m in fc.modifiers)
            locked = 0
            if lock:
                action, locked = lock_action(context, target, keys_fps(action, context.scene), cyclic=cyclic)
            if cyclic:
                add_cycles(channelbag_of(target), any(
                    m.mode_after == "REPEAT_OFFSET" for fc in bag.fcurves for m in fc.modifiers if m.type == "CYCLES"))
        except CyclicMotionError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        self.report({"INFO"}, f"Retargeted onto {n} of {total} bones: action '{action.name}'"
                    + (f", feet locked on {locked} frames" if locked else ""))
        return {"FINISHED"}


class CYCLIC_MOTION_OT_fill_gaps(bpy.types.Operator):
    """Fill the missing keys of the active armature's action from the model (a new action; filled keys are marked 'Generated')"""

    bl_idname = "cyclic_motion.fill_gaps"
    bl_label = "Fill Gaps"
    bl_options = {"REGISTER", "UNDO"}

    model_object: StringProperty(name="Model From", description="Object holding the model (default: the active armature)")

    def execute(self, context):
        try:
            obj = _armature(context)
            holder = bpy.data.objects.get(self.model_object) if self.model_object else obj
            if not has_model(holder):
                raise CyclicMotionError(f"{getattr(holder, 'name', self.model_object)!r} holds no model")
            model = cached_model(holder)
            seq, frames = action_to_sequence(obj, keys_fps(obj.animation_data.action, context.scene))
            if not np.isnan(seq.angles).any():
                raise CyclicMotionError(f"action '{obj.animation_data.action.name}' has no missing keys to fill")
            missing = np.isnan(seq.angles)
            filled = model.fill(seq)
            types = np.where(missing, "GENERATED", "KEYFRAME")
            old = obj.animation_data.action
            _, action, _, _ = key_sequence(context, filled, obj, f"{old.name} filled", frame_start=int(frames[0]),
                                           keyframe_type=types, scale_root=False, align_rest=False)
        except CyclicMotionError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        self.report({"INFO"}, f"Filled {int(missing.sum())} values: action '{action.name}' (original '{old.name}' kept)")
        return {"FINISHED"}


class CYCLIC_MOTION_OT_save_bone_map(bpy.types.Operator):
    """Save the active armature's bone map (detected, with every canonical name) as JSON to edit by hand"""

    bl_idname = "cyclic_motion.save_bone_map"
    bl_label = "Save Bone Map"
    filepath: StringProperty(subtype="FILE_PATH")
    filename_ext = ".json"

    def invoke(self, context, event):
        context.window_manager.fileselect_add(self)
        return {"RUNNING_MODAL"}

    def execute(self, context):
        try:
            obj = _armature(context)
            names = list(obj.data.bones.keys())
            key, bm, _ = detect_bone_map(names)
            from ..core.bone_maps import presets

            canon = presets()["cmu_motionbuilder"].bones
            found = bm.resolve(names) if bm is not None else {}
            out = BoneMap(f"{obj.name} bones", {c: found.get(c, "") for c in canon},
                          f"edited from preset {key or 'none'}; empty = unmapped")
            save_bone_map(out, bpy.path.abspath(self.filepath))
        except CyclicMotionError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        self.report({"INFO"}, f"Saved {self.filepath}")
        return {"FINISHED"}


class CYCLIC_MOTION_OT_action_list_add(bpy.types.Operator):
    """Add the active armature's action to the training list"""

    bl_idname = "cyclic_motion.action_list_add"
    bl_label = "Add Action"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        obj = context.view_layer.objects.active
        action = obj.animation_data.action if obj is not None and obj.animation_data else None
        if action is None:
            self.report({"ERROR"}, "the active object has no action")
            return {"CANCELLED"}
        item = context.scene.cyclic_motion_learn.actions.add()
        item.action = action
        return {"FINISHED"}


class CYCLIC_MOTION_OT_action_list_remove(bpy.types.Operator):
    """Remove the selected entry of the training list"""

    bl_idname = "cyclic_motion.action_list_remove"
    bl_label = "Remove Action"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        s = context.scene.cyclic_motion_learn
        if 0 <= s.active_index < len(s.actions):
            s.actions.remove(s.active_index)
            s.active_index = max(0, s.active_index - 1)
        return {"FINISHED"}


classes = (CYCLIC_MOTION_OT_bake_eigenwalk, CYCLIC_MOTION_OT_retarget, CYCLIC_MOTION_OT_fill_gaps,
           CYCLIC_MOTION_OT_save_bone_map, CYCLIC_MOTION_OT_action_list_add, CYCLIC_MOTION_OT_action_list_remove)
