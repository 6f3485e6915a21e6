"""Sidebar panels: the "Cyclic Motion" tab of the 3D Viewport (and Fill Gaps in the Graph Editor)."""

import bpy

from .model_store import has_model, model_names, model_plots, raw_model
from .properties import MAX_SLIDERS


class CYCLIC_MOTION_PT_main(bpy.types.Panel):
    """Cyclic Motion: import mocap, learn and dial eigen-walks, track video"""

    bl_label = "Cyclic Motion"
    bl_idname = "CYCLIC_MOTION_PT_main"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Cyclic Motion"

    def draw(self, context):
        layout = self.layout
        col = layout.column(align=True)
        col.operator("cyclic_motion.import_mocap", icon="IMPORT")
        obj = context.active_object
        if obj is not None and obj.type == "ARMATURE":
            src = obj.get("cyclic_motion_source")
            if src:
                layout.label(text=f"{src.get('file')}: {src.get('frames')} frames @ {src.get('fps'):g} fps")


class CYCLIC_MOTION_UL_actions(bpy.types.UIList):
    def draw_item(self, context, layout, data, item, icon, active_data, active_propname, index):
        layout.prop(item, "action", text="", emboss=False, icon="ACTION")


class CYCLIC_MOTION_PT_learn(bpy.types.Panel):
    bl_label = "Learn Model"
    bl_idname = "CYCLIC_MOTION_PT_learn"
    bl_parent_id = "CYCLIC_MOTION_PT_main"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Cyclic Motion"

    def draw(self, context):
        s = context.scene.cyclic_motion_learn
        layout = self.layout
        layout.prop(s, "use_list")
        if s.use_list:
            row = layout.row()
            row.template_list("CYCLIC_MOTION_UL_actions", "", s, "actions", s, "active_index", rows=3)
            col = row.column(align=True)
            col.operator("cyclic_motion.action_list_add", icon="ADD", text="")
            col.operator("cyclic_motion.action_list_remove", icon="REMOVE", text="")
        col = layout.column(align=True)
        col.prop(s, "min_period")
        col.prop(s, "max_period")
        col.prop(s, "components")
        col.prop(s, "n_fourier")
        layout.operator("cyclic_motion.learn_model", icon="LIGHT_DATA")
        layout.prop(s, "model_name")
        obj = context.active_object
        if has_model(obj):
            row = layout.row(align=True)
            row.prop(obj.cyclic_motion_walk, "model")
            row.operator("cyclic_motion.remove_model", icon="X", text="")
            layout.label(text=f"{len(model_names(obj))} model(s) on {obj.name}")
            m = raw_model(obj)
            ev = sum(list(m["explained_variance_ratio"])[: int(m["n_components"])])
            layout.label(text=f"Model: {int(m['n_components'])} components, {100 * ev:.0f}% variance")
            for src, p in zip(list(m["sources"]), list(m["periods"])):
                layout.label(text=f"  {src}: period {p:.1f} frames")
            row = layout.row(align=True)
            row.operator("cyclic_motion.export_model", icon="EXPORT")
            row.operator("cyclic_motion.import_model", icon="IMPORT")
            for name in model_plots(obj):
                layout.operator("cyclic_motion.show_plot", text=name, icon="IMAGE_DATA").image = name
        else:
            layout.operator("cyclic_motion.import_model", icon="IMPORT")


class CYCLIC_MOTION_PT_eigenwalk(bpy.types.Panel):
    bl_label = "Eigen-walk"
    bl_idname = "CYCLIC_MOTION_PT_eigenwalk"
    bl_parent_id = "CYCLIC_MOTION_PT_main"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Cyclic Motion"

    @classmethod
    def poll(cls, context):
        return has_model(context.active_object)

    def draw(self, context):
        obj = context.active_object
        w = obj.cyclic_motion_walk
        q = min(int(raw_model(obj)["n_components"]), MAX_SLIDERS)
        layout = self.layout
        layout.prop(w, "model")
        layout.prop(w, "live_preview")
        col = layout.column(align=True)
        for k in range(q):
            col.prop(w, "coeffs", index=k, text=f"Component {k + 1} (sigma)", slider=True)
        layout.prop(w, "cycle_frames")
        layout.prop(w, "n_cycles")
        layout.prop(w, "root_motion")
        layout.prop(w, "foot_lock")
        layout.operator("cyclic_motion.bake_eigenwalk", icon="ACTION")


class CYCLIC_MOTION_PT_edit(bpy.types.Panel):
    bl_label = "Retarget and Fill"
    bl_idname = "CYCLIC_MOTION_PT_edit"
    bl_parent_id = "CYCLIC_MOTION_PT_main"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Cyclic Motion"

    def draw(self, context):
        layout = self.layout
        layout.label(text="Select source, then target (active):")
        layout.operator("cyclic_motion.retarget", icon="ARMATURE_DATA")
        layout.operator("cyclic_motion.save_bone_map", icon="FILE_TEXT")
        layout.operator("cyclic_motion.fill_gaps", icon="MOD_SMOOTH")


class CYCLIC_MOTION_PT_graph_fill(bpy.types.Panel):
    bl_label = "Cyclic Motion"
    bl_idname = "CYCLIC_MOTION_PT_graph_fill"
    bl_space_type = "GRAPH_EDITOR"
    bl_region_type = "UI"
    bl_category = "Cyclic Motion"

    def draw(self, context):
        self.layout.label(text="Deleted keys are missing data:")
        self.layout.operator("cyclic_motion.fill_gaps", icon="MOD_SMOOTH")


classes = (CYCLIC_MOTION_PT_main, CYCLIC_MOTION_UL_actions, CYCLIC_MOTION_PT_learn, CYCLIC_MOTION_PT_eigenwalk,
           CYCLIC_MOTION_PT_edit, CYCLIC_MOTION_PT_graph_fill)
