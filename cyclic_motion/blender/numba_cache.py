"""Where numba caches the tracker's compiled kernels inside Blender.

By default numba writes its cache into ``__pycache__`` beside the source: for
an installed extension that is the extension's own folder, which Blender
clears on every upgrade (and which may not be writable). An installed
extension caches in its user directory instead
(:func:`bpy.utils.extension_path_user`), which survives upgrades. A
development checkout imported as plain ``cyclic_motion`` keeps numba's
default.
"""

import os
import sys

import bpy


def extension_package(package):
    """The extension's own package (``bl_ext.<repo>.<id>``) of a module package name, or None outside one."""
    parts = package.split(".")
    return ".".join(parts[:3]) if len(parts) >= 3 and parts[0] == "bl_ext" else None


def use_extension_cache(package):
    """Point numba's cache at the extension's user directory (before the kernels are compiled); the directory or None."""
    ext = extension_package(package)
    if ext is None or os.environ.get("NUMBA_CACHE_DIR"):
        return os.environ.get("NUMBA_CACHE_DIR") or None
    path = bpy.utils.extension_path_user(ext, path="numba", create=True)
    os.environ["NUMBA_CACHE_DIR"] = path
    if "numba" in sys.modules:
        # numba read its configuration when it was imported; the kernels' caches read this when they are made.
        sys.modules["numba"].config.CACHE_DIR = path
    return path
