"""Property groups: one per kind of data the add-on keeps in the scene or on objects."""

import bpy
from bpy.props import (BoolProperty, CollectionProperty, EnumProperty, FloatProperty, FloatVectorProperty, IntProperty,
                       PointerProperty, StringProperty)

MAX_SLIDERS = 10


class CyclicMotionActionItem(bpy.types.PropertyGroup):
    """One training action in the Learn list."""

    action: PointerProperty(type=bpy.types.Action, name="Action")


class CyclicMotionLearnSettings(bpy.types.PropertyGroup):
    """How to learn a model (Scene > cyclic_motion_learn)."""

    use_list: BoolProperty(name="Use Action List", default=False,
                           description="Learn from the listed actions (through the active armature) "
                                       "instead of the selected armatures' actions")
    actions: CollectionProperty(type=CyclicMotionActionItem)
    active_index: IntProperty()
    min_period: FloatProperty(name="Min Period", default=0.0, min=0.0,
                              description="Shortest cycle in frames (0: 50 frames at 120 fps, scaled by fps)")
    max_period: FloatProperty(name="Max Period", default=0.0, min=0.0,
                              description="Longest cycle in frames (0: 250 frames at 120 fps, scaled by fps)")
    components: IntProperty(name="Components", default=0, min=0, max=MAX_SLIDERS,
                            description="Number of principal components (0: explain 90% of the variance, at most 10)")
    n_fourier: IntProperty(name="Fourier Coefficients", default=20, min=3, max=63,
                           description="Real Fourier coefficients per angle (the paper's 20)")
    model_name: StringProperty(name="Model Name", default="walk",
                               description="Name the model is stored under on the armature (a model of the same "
                                           "name is replaced; another name adds a model, e.g. walk and run)")


def _preview(self, context):
    from .eigenwalk import update_preview

    update_preview(self.id_data, context)


#: Foot locking choices of Bake and Retarget (blender/foot_locking.py).
FOOT_LOCK_ITEMS = (
    ("AUTO", "Auto", "Lock the feet when the rig's legs differ in length from the motion's skeleton"),
    ("ON", "On", "Always pin the stance foot (the changed keys are typed 'Generated')"),
    ("OFF", "Off", "Keep the angles as they are"),
)

_model_items_keep = []  # Blender needs the enum item strings kept alive while it shows them


def _model_items(self, context):
    from .model_store import model_names

    names = model_names(self.id_data)
    _model_items_keep[:] = [(n, n, f"Use the model {n!r}") for n in names] or [("", "(none)", "No model")]
    return _model_items_keep


def _get_model(self):
    from .model_store import active_model_name, model_names

    names = model_names(self.id_data)
    active = active_model_name(self.id_data)
    return names.index(active) if active in names else 0


def _set_model(self, value):
    from .model_store import model_names, set_active_model

    names = model_names(self.id_data)
    if 0 <= value < len(names):
        set_active_model(self.id_data, names[value])


class CyclicMotionEigenWalk(bpy.types.PropertyGroup):
    """Sliders of an eigen-walk (Object > cyclic_motion_walk, on the armature holding the model)."""

    model: EnumProperty(name="Model", items=_model_items, get=_get_model, set=_set_model, update=_preview,
                        description="The model on this armature that the sliders, Bake, Fill and Track use")
    coeffs: FloatVectorProperty(name="Coefficients", size=MAX_SLIDERS, min=-3.0, max=3.0, default=[0.0] * MAX_SLIDERS,
                                description="Component coefficients in units of the prior's sigma", update=_preview)
    cycle_frames: IntProperty(name="Cycle Length", default=0, min=0, max=2000, update=_preview,
                              description="Frames per cycle (speed); 0: the training data's mean cycle at scene fps")
    n_cycles: IntProperty(name="Cycles", default=2, min=1, max=1000,
                          description="How many cycles the baked action plays (Cycles modifier range)")
    root_motion: BoolProperty(name="Root Motion", default=True, update=_preview,
                              description="Walk forward by what keeps the stance foot planted (off: in place)")
    foot_lock: EnumProperty(name="Foot Lock", items=FOOT_LOCK_ITEMS, default="AUTO",
                            description="Pin the stance foot with a hip-knee-ankle IK when baking")
    live_preview: BoolProperty(name="Live Preview", default=False, update=_preview,
                               description="Show the walk on the armature while the sliders move "
                                           "(a preview action; the armature's own action is restored when off)")


classes = (CyclicMotionActionItem, CyclicMotionLearnSettings, CyclicMotionEigenWalk)


def register_properties():
    bpy.types.Scene.cyclic_motion_learn = PointerProperty(type=CyclicMotionLearnSettings)
    bpy.types.Object.cyclic_motion_walk = PointerProperty(type=CyclicMotionEigenWalk)


def unregister_properties():
    del bpy.types.Object.cyclic_motion_walk
    del bpy.types.Scene.cyclic_motion_learn
