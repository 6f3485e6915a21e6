"""Sidebar panels ("Cyclic Motion" tab)."""

import bpy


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
        col.label(text="Motion Capture")
        col.operator("cyclic_motion.import_mocap", icon="IMPORT")
        obj = context.active_object
        if obj is not None and obj.type == "ARMATURE":
            src = obj.get("cyclic_motion_source")
            if src:
                layout.label(text=f"{src.get('file')}: {src.get('frames')} frames @ {src.get('fps'):g} fps")


classes = (CYCLIC_MOTION_PT_main,)
