"""Blender layer: the only part of cyclic_motion that imports bpy.

Operators stay thin: they gather settings, call one function, report. Classes
are registered from one tuple and unregistered in reverse.
"""

import bpy

from . import ops_import, panels

classes = ops_import.classes + panels.classes


def register():
    """Register every class, the File > Import entry and the CLI command."""
    for cls in classes:
        bpy.utils.register_class(cls)
    bpy.types.TOPBAR_MT_file_import.append(ops_import.menu_import)


def unregister():
    """Undo :func:`register` in reverse order."""
    bpy.types.TOPBAR_MT_file_import.remove(ops_import.menu_import)
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)
