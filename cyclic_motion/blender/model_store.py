"""Learned models stored on an armature object as versioned custom-property dicts.

An armature holds any number of named models (a walk and a run, say) and one
of them is active: the eigen-walk sliders, Bake, Fill and Track use the active
one. The store (``obj["cyclic_motion_models"]``)::

    {"store_version": 2, "active": "walk",
     "models": {"walk": <model dict>, "run": <model dict>},
     "plots": {"walk": [image names], "run": [...]}}

Each model dict is the model's :meth:`to_dict` form (with its own
``schema_version``). ID properties keep flat lists of doubles exactly but not
nested lists, so every multi-dimensional array is stored flat with a
``"<key>__shape"`` entry beside it.

Backward compatibility: files of store version 1 hold a single model in
``obj["cyclic_motion_model"]`` (and its plots in ``obj["cyclic_motion_plots"]``).
They are read as one model named ``"model"``, and moved into the store the
first time a model is stored on that object.
"""

import numpy as np

from ..core.errors import ModelError
from ..core.model import CyclicMotionModel

STORE = "cyclic_motion_models"
STORE_VERSION = 2
#: The single model of store version 1 (read, migrated on the next write).
LEGACY_PROP = "cyclic_motion_model"
LEGACY_PLOTS = "cyclic_motion_plots"
LEGACY_NAME = "model"


def _flatten(d):
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out[k] = _flatten(v)
        elif isinstance(v, list) and v and isinstance(v[0], list):
            a = np.asarray(v)
            if a.dtype.kind in "fiu":
                out[k] = a.astype(np.float64).ravel().tolist()
                out[k + "__shape"] = list(a.shape)
            else:
                out[k] = [str(x) for x in a.ravel().tolist()]
                out[k + "__shape"] = list(a.shape)
        else:
            out[k] = v
    return out


def _unflatten(d):
    out = {}
    for k, v in d.items():
        if k.endswith("__shape"):
            continue
        if hasattr(v, "to_dict"):
            v = v.to_dict()
        if isinstance(v, dict):
            out[k] = _unflatten(v)
            continue
        if hasattr(v, "to_list"):
            v = v.to_list()
        if k + "__shape" in d:
            shape = [int(x) for x in (d[k + "__shape"].to_list() if hasattr(d[k + "__shape"], "to_list") else d[k + "__shape"])]
            v = np.asarray(v).reshape(shape).tolist()
        out[k] = v
    return out


def _plain(v):
    return v.to_dict() if hasattr(v, "to_dict") else dict(v)


def _migrate(obj):
    """Move a version-1 single model into the store (no-op if there is none)."""
    if STORE in obj.keys():
        return
    store = {"store_version": STORE_VERSION, "active": "", "models": {}, "plots": {}}
    if LEGACY_PROP in obj.keys():
        store["models"][LEGACY_NAME] = _plain(obj[LEGACY_PROP])
        store["plots"][LEGACY_NAME] = [str(n) for n in obj.get(LEGACY_PLOTS, [])]
        store["active"] = LEGACY_NAME
    obj[STORE] = store
    for key in (LEGACY_PROP, LEGACY_PLOTS):
        if key in obj.keys():
            del obj[key]


def _check_store(obj):
    version = int(obj[STORE].get("store_version", 0))
    if version != STORE_VERSION:
        raise ModelError(f"{obj.name!r}: model store version {version} is not supported "
                         f"(this version reads {STORE_VERSION} and the single model of version 1)")
    return obj[STORE]


def model_names(obj):
    """list of str: the names of the models on ``obj`` (empty if none)."""
    if obj is None:
        return []
    if STORE in obj.keys():
        return sorted(_check_store(obj)["models"].keys())
    return [LEGACY_NAME] if LEGACY_PROP in obj.keys() else []


def active_model_name(obj):
    """str: the name of the model the sliders, Bake, Fill and Track use ('' if none)."""
    names = model_names(obj)
    if not names:
        return ""
    if STORE not in obj.keys():
        return LEGACY_NAME
    active = str(obj[STORE].get("active", ""))
    return active if active in names else names[0]


def set_active_model(obj, name):
    """Make the model ``name`` on ``obj`` the active one.

    Raises
    ------
    ModelError
        If ``obj`` holds no model of that name.
    """
    if name not in model_names(obj):
        raise ModelError(f"{obj.name!r} holds no model {name!r} (it holds {model_names(obj)})")
    _migrate(obj)
    obj[STORE]["active"] = name


def store_model(obj, model, name=LEGACY_NAME, plots=None):
    """Put a fitted model on an object under ``name`` (replacing one of that name) and make it active.

    Parameters
    ----------
    obj : bpy.types.Object
    model : CyclicMotionModel
    name : str
    plots : list of str, optional
        Names of the model's plot images.
    """
    name = str(name).strip()
    if not name:
        raise ModelError("a model needs a name")
    _migrate(obj)
    _check_store(obj)
    obj[STORE]["models"][name] = _flatten(model.to_dict())
    obj[STORE]["plots"][name] = list(plots or [])
    obj[STORE]["active"] = name


def remove_model(obj, name):
    """Delete the model ``name`` from ``obj``; another one (if any) becomes active."""
    if name not in model_names(obj):
        raise ModelError(f"{obj.name!r} holds no model {name!r}")
    _migrate(obj)
    del obj[STORE]["models"][name]
    if name in obj[STORE]["plots"].keys():
        del obj[STORE]["plots"][name]
    rest = model_names(obj)
    obj[STORE]["active"] = rest[0] if rest else ""


def has_model(obj):
    """bool: whether ``obj`` carries a model."""
    return bool(model_names(obj))


def raw_model(obj, name=None):
    """The stored (flattened) dict of model ``name`` (default the active one), as ID properties.

    Raises
    ------
    ModelError
        If there is none.
    """
    if obj is None:
        raise ModelError("no active object: select the armature that holds the model")
    if not has_model(obj):
        raise ModelError(f"{obj.name!r} holds no cyclic motion model: learn one or import a model file first")
    name = active_model_name(obj) if name is None else name
    if STORE not in obj.keys():
        return obj[LEGACY_PROP]
    models = _check_store(obj)["models"]
    if name not in models.keys():
        raise ModelError(f"{obj.name!r} holds no model {name!r} (it holds {model_names(obj)})")
    return models[name]


def model_plots(obj, name=None):
    """list of str: plot image names of model ``name`` (default the active one)."""
    if not has_model(obj):
        return []
    name = active_model_name(obj) if name is None else name
    if STORE not in obj.keys():
        return [str(n) for n in obj.get(LEGACY_PLOTS, [])]
    return [str(n) for n in obj[STORE]["plots"].get(name, [])]


def load_model(obj, name=None):
    """The model ``name`` stored on ``obj`` (default the active one).

    Raises
    ------
    ModelError
        If there is none, or it is from an unsupported schema version.
    """
    d = _unflatten(_plain(raw_model(obj, name)))
    return CyclicMotionModel.from_dict(d)
