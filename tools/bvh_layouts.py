"""Write a CMU BVH file in the layout of another public mocap library.

The motion is the CMU file's, exactly (same world joint positions, up to the
printed digits); only the file's conventions change:

``lr``
    A static ``joint_Root`` above ``Hips``, six channels (positions, then
    rotations) on every joint, the position channels holding each bone's
    offset, joint names with ``_L``/``_R`` suffixes (``UpperLeg_L``,
    ``LowerArm_R``), as in several public game and research datasets.
``mixamo``
    ``mixamorig:`` names, six channels on every joint as Blender's BVH exporter
    writes a Mixamo armature by default, rotation channels in ``Z X Y`` order.

CMU joints that these skeletons do not have (``LHipJoint``, ``Neck1``,
``LeftFingerBase``, ...) are kept under a name in the layout's style, because
removing a rotating joint would change the motion. Used by the tests
(tests/core/test_bvh_layouts.py, tests/blender/test_import.py) and for
benchmarks on non-CMU skeletons::

    python tools/bvh_layouts.py IN.bvh OUT.bvh --layout lr --unit cm
"""

import argparse
import pathlib
import sys

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))

from cyclic_motion.core.bvh import UNITS, read_bvh  # noqa: E402
from cyclic_motion.core.rotations import euler_to_matrix, matrix_to_euler  # noqa: E402

_SIDES = {"Left": "L", "Right": "R"}

#: CMU joint -> ``_L``/``_R`` layout name (sides added by :func:`layout_name`).
LR_NAMES = {
    "Hips": "Hips", "LowerBack": "Spine", "Spine": "Chest", "Spine1": "Chest2", "Neck": "Neck",
    "Neck1": "Neck2", "Head": "Head", "HipJoint": "HipJoint", "UpLeg": "UpperLeg", "Leg": "LowerLeg",
    "Foot": "Foot", "ToeBase": "Toes", "Shoulder": "Shoulder", "Arm": "UpperArm", "ForeArm": "LowerArm",
    "Hand": "Hand", "FingerBase": "Fingers", "HandIndex1": "Index", "Thumb": "Thumb",
}

#: CMU joint -> Mixamo name (without the ``mixamorig:`` namespace).
MIXAMO_NAMES = {
    "Hips": "Hips", "LowerBack": "Spine", "Spine": "Spine1", "Spine1": "Spine2", "Neck": "Neck",
    "Neck1": "Neck1", "Head": "Head", "HipJoint": "{side}HipJoint", "UpLeg": "{side}UpLeg",
    "Leg": "{side}Leg", "Foot": "{side}Foot", "ToeBase": "{side}ToeBase", "Shoulder": "{side}Shoulder",
    "Arm": "{side}Arm", "ForeArm": "{side}ForeArm", "Hand": "{side}Hand", "FingerBase": "{side}HandPalm",
    "HandIndex1": "{side}HandIndex1", "Thumb": "{side}HandThumb1",
}

LAYOUTS = ("lr", "mixamo")


def _split_side(name):
    """CMU name -> (side "Left"/"Right"/None, base name)."""
    for side, short in _SIDES.items():
        if name.startswith(side):
            return side, name[len(side):]
        if name.startswith(short) and name[1:2].isupper():  # LHipJoint, LThumb
            return side, name[1:]
    return None, name


def layout_name(cmu_name, layout):
    """The name of a CMU joint in ``layout``."""
    side, base = _split_side(cmu_name)
    if layout == "lr":
        name = LR_NAMES[base]
        return f"{name}_{_SIDES[side]}" if side else name
    name = MIXAMO_NAMES[base].format(side=side or "")
    return "mixamorig:" + name


def convert(src, layout="lr", unit="cm", offset_scale=1.0, precision=6):
    """BVH text of a CMU file in another layout.

    Parameters
    ----------
    src : path
        A CMU BVH file.
    layout : {"lr", "mixamo"}
    unit : str
        Key of :data:`~cyclic_motion.core.bvh.UNITS`: the length unit written.
    offset_scale : float
        Scale of the OFFSET lines against the position channels (1: equal).
        Position channels replace the offsets (Blender's reading), so another
        value changes the rest pose but not the motion.
    precision : int
        Decimals written.

    Returns
    -------
    str
    """
    if layout not in LAYOUTS:
        raise ValueError(f"layout must be one of {LAYOUTS}")
    seq = read_bvh(src, scale=UNITS["cmu"], trim=False)
    sk = seq.skeleton
    per_metre = 1.0 / UNITS[unit]
    order = "ZYX" if layout == "lr" else "ZXY"
    T = seq.n_frames
    fmt = f"{{:.{precision}f}}"

    def vec(v):
        return " ".join(fmt.format(x) for x in v)

    chans = f"CHANNELS 6 Xposition Yposition Zposition {' '.join(a + 'rotation' for a in order)}"
    lines, columns = ["HIERARCHY"], []
    depth0 = 0
    if layout == "lr":
        lines += ["ROOT joint_Root", "{", "\tOFFSET 0 0 0", "\t" + chans]
        columns.append(np.zeros((T, 6)))
        depth0 = 1
    index = {c: i for i, c in enumerate(seq.channels)}

    def rotation(j):
        if j == 0:
            R = euler_to_matrix(seq.root_rotation, seq.rotation_order)
        else:
            R = euler_to_matrix(seq.angles[:, [index[f"{sk.names[j]}:{a}rotation"] for a in sk.orders[j]]], sk.orders[j])
        return np.rad2deg(matrix_to_euler(R, order))

    stack = [(0, depth0, False)]
    while stack:
        j, depth, closing = stack.pop()
        ind = "\t" * depth
        if closing:
            if not sk.children(j):
                lines += [ind + "\tEnd Site", ind + "\t{", ind + "\t\tOFFSET " + vec(sk.end_offsets[j] * per_metre), ind + "\t}"]
            lines.append(ind + "}")
            continue
        kind = "JOINT" if depth else "ROOT"
        offset = sk.offsets[j] * per_metre
        lines += [f"{ind}{kind} {layout_name(sk.names[j], layout)}", ind + "{",
                  f"{ind}\tOFFSET {vec(offset * offset_scale)}", ind + "\t" + chans]
        position = seq.root_position * per_metre if j == 0 else np.tile(offset, (T, 1))
        columns.append(np.column_stack([position, rotation(j)]))
        stack.append((j, depth, True))
        stack += [(c, depth + 1, False) for c in reversed(sk.children(j))]
    if layout == "lr":
        lines.append("}")
    values = np.nan_to_num(np.concatenate(columns, axis=1))  # all-zero frames read as missing
    lines += ["MOTION", f"Frames: {T}", f"Frame Time: {1.0 / seq.fps:.7f}"]
    lines += [" ".join(fmt.format(x) for x in row) for row in values]
    return "\n".join(lines) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("src")
    ap.add_argument("out")
    ap.add_argument("--layout", choices=LAYOUTS, default="lr")
    ap.add_argument("--unit", choices=sorted(UNITS), default="cm")
    args = ap.parse_args(argv)
    pathlib.Path(args.out).write_text(convert(args.src, args.layout, args.unit))


if __name__ == "__main__":
    main()
