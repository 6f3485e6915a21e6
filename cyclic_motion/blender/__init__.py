"""Blender layer: the only part of cyclic_motion that imports bpy.

Operators stay thin: they gather settings, call one function, report. Classes
are registered from one tuple and unregistered in reverse.
"""

import bpy

from .numba_cache import use_extension_cache

# Before any module below imports the compiled kernels.
use_extension_cache(__package__)

from . import ops_footage, ops_import, ops_model, ops_track, ops_walk, panels, properties  # noqa: E402

classes = properties.classes + ops_import.classes + ops_model.classes + ops_walk.classes + panels.classes
# Sub-panels after the main panel they belong to.
classes += ops_footage.classes + ops_track.classes

_cli_handle = None


def cli_command(argv):
    """``blender -b -c cyclic_motion ARGS``: the same command line as ``python -m cyclic_motion``."""
    from ..cli import main

    return main(list(argv))


def register():
    """Register every class, the File > Import entry and the CLI command."""
    global _cli_handle
    for cls in classes:
        bpy.utils.register_class(cls)
    properties.register_properties()
    ops_track.register_properties()
    bpy.types.TOPBAR_MT_file_import.append(ops_import.menu_import)
    _cli_handle = bpy.utils.register_cli_command("cyclic_motion", cli_command)


def unregister():
    """Undo :func:`register` in reverse order."""
    global _cli_handle
    if _cli_handle is not None:
        bpy.utils.unregister_cli_command(_cli_handle)
        _cli_handle = None
    bpy.types.TOPBAR_MT_file_import.remove(ops_import.menu_import)
    ops_track.unregister_properties()
    properties.unregister_properties()
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)
