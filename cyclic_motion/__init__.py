"""cyclic_motion: learn and track cyclic human motion (Ormoneit et al., NIPS 2000).

The package is layered (see docs/ARCHITECTURE.md): ``core`` (numpy + scipy),
``tracking`` (core + OpenCV) and ``blender`` (the only part importing ``bpy``).
Importing this package imports neither ``bpy`` nor OpenCV, so the command line
and the core work in any Python.
"""

__version__ = "0.1.0"


def register():
    """Register the Blender add-on (imports ``bpy`` lazily)."""
    from .blender import register as _register

    _register()


def unregister():
    """Unregister the Blender add-on."""
    from .blender import unregister as _unregister

    _unregister()
