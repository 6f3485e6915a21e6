"""Blender properties derived from an options dataclass, so that the UI and the command line share its defaults.

Every field of the dataclass that is a command-line flag (it has a ``help``
in its metadata: :func:`~cyclic_motion.tracking.options.cli_fields`) becomes a
property of the same name, default and description: ints and floats as
Int/FloatProperty, booleans as BoolProperty, ``baseline`` as an enum.
"""

import dataclasses

import numpy as np

from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty

from ..tracking.options import BASELINES, cli_fields, field_default

#: Bounds of the integer properties (the dataclass checks the values; these keep the sliders sane).
INT_BOUNDS = {"particles": (1, 1000000), "seed": (0, 2**31 - 1), "n_points": (4, 200), "threads": (1, 64)}


def _title(name):
    return {"n_points": "Points per Limb"}.get(name, name.replace("_", " ").title())


def option_properties(cls):
    """``{field name: bpy property}`` for the flag fields of dataclass ``cls``."""
    props = {}
    for f in cli_fields(cls):
        default, text = field_default(f), f.metadata["help"]
        desc = text[0].upper() + text[1:]
        if f.name == "baseline":
            items = [("NONE", "Tracker", "The tracker with its terms")] + [
                (b.upper().replace("-", "_"), b, f"The {b} baseline") for b in BASELINES if b]
            props[f.name] = EnumProperty(name="Baseline", items=items, default="NONE", description=desc)
        elif f.type is bool:
            props[f.name] = BoolProperty(name=_title(f.name), default=default, description=desc)
        elif f.type is int:
            lo, hi = INT_BOUNDS.get(f.name, (0, 2**31 - 1))
            props[f.name] = IntProperty(name=_title(f.name), default=default, min=lo, max=hi, description=desc)
        elif f.type is float:
            props[f.name] = FloatProperty(name=_title(f.name), default=default, min=0.0, description=desc)
    return props


def options_from_settings(settings, cls):
    """An instance of ``cls`` from a PropertyGroup holding :func:`option_properties`."""
    values = {}
    for f in cli_fields(cls):
        v = getattr(settings, f.name)
        if f.name == "baseline":
            v = None if v == "NONE" else v.lower().replace("_", "-")
        elif f.type is float and np.float32(v) == np.float32(field_default(f)):
            # Blender's float properties are single precision: the default comes back as 0.10000000149 for
            # 0.1, and the operator would not run the tracker the command line runs.
            v = field_default(f)
        values[f.name] = v
    return dataclasses.replace(cls(), **values)
