"""Operators on models: learn (modal, with progress and ESC), export/import .npz, show plots."""

import os

import bpy
from bpy.props import StringProperty
from bpy_extras.io_utils import ExportHelper, ImportHelper

from ..core.errors import CyclicMotionError
from ..core.model import CyclicMotionModel
from .learning import learn_steps
from .modal_job import ModalJob
from .model_store import active_model_name, has_model, load_model, remove_model, store_model


class CYCLIC_MOTION_OT_learn_model(ModalJob, bpy.types.Operator):
    """Learn an eigen-walk model from the selected armatures' actions (or the action list) and store it on the active armature"""

    bl_idname = "cyclic_motion.learn_model"
    bl_label = "Learn Model"
    bl_options = {"REGISTER", "UNDO"}
    label = "Learning"

    @classmethod
    def poll(cls, context):
        return context.view_layer.objects.active is not None

    def job(self, context):
        # Nothing is stored before the last step, so ESC leaves the scene as it was.
        return learn_steps(context, context.scene.cyclic_motion_learn, context.view_layer.objects.active)


class CYCLIC_MOTION_OT_export_model(bpy.types.Operator, ExportHelper):
    """Save the active armature's chosen model as .npz (the file the command line reads and writes)"""

    bl_idname = "cyclic_motion.export_model"
    bl_label = "Export Model"
    filename_ext = ".npz"
    filter_glob: StringProperty(default="*.npz", options={"HIDDEN"})

    @classmethod
    def poll(cls, context):
        return has_model(context.view_layer.objects.active)

    def execute(self, context):
        try:
            load_model(context.view_layer.objects.active).save(bpy.path.abspath(self.filepath))
        except CyclicMotionError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        self.report({"INFO"}, f"Saved model to {self.filepath}")
        return {"FINISHED"}


class CYCLIC_MOTION_OT_import_model(bpy.types.Operator, ImportHelper):
    """Load a model .npz onto the active armature (under a name; it becomes the chosen model)"""

    bl_idname = "cyclic_motion.import_model"
    bl_label = "Import Model"
    bl_options = {"REGISTER", "UNDO"}
    filename_ext = ".npz"
    filter_glob: StringProperty(default="*.npz", options={"HIDDEN"})
    model_name: StringProperty(name="Model Name", default="",
                               description="Name to store the model under (empty: the file's name)")

    def execute(self, context):
        obj = context.view_layer.objects.active
        if obj is None or obj.type != "ARMATURE":
            self.report({"ERROR"}, "make the armature that will hold the model active")
            return {"CANCELLED"}
        try:
            model = CyclicMotionModel.load(bpy.path.abspath(self.filepath))
            bones = set(obj.data.bones.keys())
            unknown = sorted({c.rpartition(":")[0] for c in model.channels_} - bones)
            if len(unknown) == len({c.rpartition(":")[0] for c in model.channels_}):
                # Not one bone of the model exists here: almost surely the wrong rig.
                raise CyclicMotionError(f"no bone of {obj.name!r} is in the model (model bones start {unknown[:3]})")
            name = self.model_name.strip() or os.path.splitext(os.path.basename(self.filepath))[0]
            store_model(obj, model, name)
        except CyclicMotionError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        self.report({"INFO"}, f"Loaded a {model.n_components_}-component model onto {obj.name} as {name!r}")
        return {"FINISHED"}


class CYCLIC_MOTION_OT_remove_model(bpy.types.Operator):
    """Remove the chosen model from the active armature (another one on it becomes the chosen model)"""

    bl_idname = "cyclic_motion.remove_model"
    bl_label = "Remove Model"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return has_model(context.view_layer.objects.active)

    def execute(self, context):
        obj = context.view_layer.objects.active
        name = active_model_name(obj)
        try:
            remove_model(obj, name)
        except CyclicMotionError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        self.report({"INFO"}, f"Removed the model {name!r} from {obj.name}")
        return {"FINISHED"}


class CYCLIC_MOTION_OT_show_plot(bpy.types.Operator):
    """Show a model plot in an Image Editor (or a new window if there is none)"""

    bl_idname = "cyclic_motion.show_plot"
    bl_label = "Show Plot"
    image: StringProperty()

    def execute(self, context):
        image = bpy.data.images.get(self.image)
        if image is None:
            self.report({"ERROR"}, f"no image {self.image!r}")
            return {"CANCELLED"}
        screen = context.screen
        area = next((a for a in screen.areas if a.type == "IMAGE_EDITOR"), None) if screen else None
        if area is None:
            bpy.ops.wm.window_new()
            area = context.window_manager.windows[-1].screen.areas[0]
            area.type = "IMAGE_EDITOR"
        area.spaces.active.image = image
        return {"FINISHED"}


classes = (CYCLIC_MOTION_OT_learn_model, CYCLIC_MOTION_OT_export_model, CYCLIC_MOTION_OT_import_model,
           CYCLIC_MOTION_OT_remove_model, CYCLIC_MOTION_OT_show_plot)
