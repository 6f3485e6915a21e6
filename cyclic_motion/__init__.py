"""cyclic_motion: learn and track cyclic human motion (Ormoneit et al., NIPS 2000).

The package is layered (see docs/ARCHITECTURE.md): ``core`` (numpy + scipy),
``tracking`` (core + OpenCV + numba) and ``blender`` (the only part importing
``bpy``). ``import cyclic_motion`` imports none of them: the public names
below load their modules on first use, and the Blender add-on registers
lazily (:func:`register`).

The public API::

    import cyclic_motion as cm
    walks = [cm.read_mocap(p) for p in paths]            # BVH or NPZ -> MotionSequence
    model = cm.CyclicMotionModel().fit(walks)            # cycles, alignment, FPCA
    model.save("model.npz"); model = cm.CyclicMotionModel.load("model.npz")
    result = cm.track("footage_dir", model, particles=2000, seed=0, frames=30)
    result.joints, result.joint_names, result.angles, result.root_position, result.spread
    result.save("result.npz")                            # as the ``track`` command writes it
    cm.evaluate(result, cm.read_truth("footage_dir"))    # MPJPE and more, for rendered footage
"""

import importlib

__version__ = "0.1.0"

#: Public name -> (module, attribute), imported on first access.
_API = {
    "read_mocap": (".core.mocap_io", "read_mocap"),
    "write_mocap": (".core.mocap_io", "write_sequence"),
    "MotionSequence": (".core.sequence", "MotionSequence"),
    "CyclicMotionModel": (".core.model", "CyclicMotionModel"),
    "CyclicMotionError": (".core.errors", "CyclicMotionError"),
    "read_truth": (".core.truth", "read_truth"),
    "evaluate": (".core.evaluation", "evaluate"),
    "track": (".tracking.api", "track"),
    "Tracker": (".tracking.engine", "Tracker"),
    "TrackerOptions": (".tracking.options", "TrackerOptions"),
    "TrackingResult": (".tracking.result", "TrackingResult"),
    "load_problem": (".tracking.problem", "load_problem"),
}

__all__ = sorted(_API) + ["register", "unregister"]


def __getattr__(name):
    try:
        module, attr = _API[name]
    except KeyError:
        raise AttributeError(f"module 'cyclic_motion' has no attribute {name!r}") from None
    value = getattr(importlib.import_module(module, __name__), attr)
    globals()[name] = value
    return value


def __dir__():
    return __all__


def register():
    """Register the Blender add-on (imports ``bpy`` lazily)."""
    from .blender import register as _register

    _register()


def unregister():
    """Unregister the Blender add-on."""
    from .blender import unregister as _unregister

    _unregister()
