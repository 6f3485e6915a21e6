"""Headless entry points: what the CLI does in Blender (no UI, same functions as the operators)."""

import os
import tempfile

import bpy

from ..core.errors import CyclicMotionError
from .mocap_import import import_mocap


def save_blend(path):
    """Save the current file to ``path`` atomically (a failed save leaves no partial file)."""
    path = os.path.abspath(path)
    directory = os.path.dirname(path)
    if not os.path.isdir(directory):
        raise CyclicMotionError(f"{path}: directory {directory} does not exist")
    fd, tmp = tempfile.mkstemp(suffix=".blend", dir=directory, prefix=".tmp-")
    os.close(fd)
    try:
        bpy.ops.wm.save_as_mainfile(filepath=tmp, copy=True, compress=True)
        os.replace(tmp, path)
    finally:
        # Blender also leaves a backup of the temporary name (".blend1") beside it.
        for leftover in (tmp, tmp + "1"):
            if os.path.exists(leftover):
                os.unlink(leftover)


def import_files(files, out, target_rig=None, trim=True, frame_start=1, fps_mode="KEEP"):
    """Import motion files into a fresh scene and save it.

    Parameters
    ----------
    files : list of str
    out : str
        .blend to write.
    target_rig : str, optional
        A .blend whose first armature every file is retargeted onto (one action each).
    trim, frame_start, fps_mode
        As :func:`cyclic_motion.blender.mocap_import.import_mocap`.

    Returns
    -------
    list of str
        One summary line per file.
    """
    bpy.ops.wm.read_factory_settings(use_empty=True)
    context = bpy.context
    target = "NEW"
    if target_rig is not None:
        if not os.path.isfile(target_rig):
            raise CyclicMotionError(f"{target_rig}: file not found")
        with bpy.data.libraries.load(os.path.abspath(target_rig)) as (src, dst):
            dst.objects = list(src.objects)
        rig = next((o for o in dst.objects if o is not None and o.type == "ARMATURE"), None)
        if rig is None:
            raise CyclicMotionError(f"{target_rig}: has no armature")
        context.collection.objects.link(rig)
        context.view_layer.objects.active = rig
        target = "ACTIVE"
    lines = []
    for path in files:
        _, _, summary = import_mocap(context, os.path.abspath(path), target=target, trim=trim,
                                     frame_start=frame_start, fps_mode=fps_mode)
        lines.append(summary)
    save_blend(out)
    return lines


def ensure_registered():
    """Register the add-on in a bare ``bpy`` module (``python -m``); a no-op inside Blender."""
    if not hasattr(bpy.types, "CYCLIC_MOTION_OT_import_mocap"):
        from .. import register

        register()


def open_blend(path):
    """Open a .blend for a headless command (errors name the file)."""
    if not os.path.isfile(path):
        raise CyclicMotionError(f"{path}: file not found")
    try:
        bpy.ops.wm.open_mainfile(filepath=os.path.abspath(path))
    except RuntimeError as exc:
        raise CyclicMotionError(f"{path}: cannot open as a .blend ({str(exc).strip()})") from None
    ensure_registered()


def armature(name):
    """The armature object ``name`` of the open file; made active and selected."""
    obj = bpy.data.objects.get(name)
    if obj is None or obj.type != "ARMATURE":
        names = [o.name for o in bpy.data.objects if o.type == "ARMATURE"]
        raise CyclicMotionError(f"no armature {name!r} in the file (armatures: {names[:8]})")
    bpy.context.view_layer.objects.active = obj
    obj.select_set(True)
    return obj


def run_operator(op, **kw):
    """Call an operator; turn its error report into the domain error the CLI prints."""
    try:
        result = op(**kw)
    except RuntimeError as exc:
        raise CyclicMotionError(str(exc).strip().removeprefix("Error: ")) from None
    if "FINISHED" not in result:
        raise CyclicMotionError(f"{op.idname()} did not finish")
