"""The learned model stored on an armature object as a versioned custom-property dict.

``obj["cyclic_motion_model"]`` holds the model's :meth:`to_dict` form. ID
properties keep flat lists of doubles exactly but not nested lists, so every
multi-dimensional array is stored flat with a ``"<key>__shape"`` entry beside it.
"""

import numpy as np

from ..core.errors import ModelError
from ..core.model import CyclicMotionModel

PROP = "cyclic_motion_model"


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


def store_model(obj, model):
    """Put a fitted model on an object (replacing a previous one)."""
    obj[PROP] = _flatten(model.to_dict())


def has_model(obj):
    """bool: whether ``obj`` carries a model."""
    return obj is not None and PROP in obj.keys()


def load_model(obj):
    """The model stored on ``obj``.

    Raises
    ------
    ModelError
        If there is none, or it is from an unsupported schema version.
    """
    if obj is None:
        raise ModelError("no active object: select the armature that holds the model")
    if not has_model(obj):
        raise ModelError(f"{obj.name!r} holds no cyclic motion model: learn one or import a model file first")
    raw = obj[PROP]
    d = _unflatten(raw.to_dict() if hasattr(raw, "to_dict") else dict(raw))
    return CyclicMotionModel.from_dict(d)
