"""BVH files in other libraries' layouts, written from CMU data (tools/bvh_layouts.py): a static
helper root, six channels on every joint, _L/_R or mixamorig: names, any length unit. The truth is
the CMU file itself: the same world joint positions in metres."""

import numpy as np
import pytest

from cyclic_motion.core.bvh import UNITS, parse_bvh, read_bvh
from cyclic_motion.core.rotations import axis_rotation
from cyclic_motion.core.skeleton import forward_kinematics, local_rotations
from tools.bvh_layouts import convert


def world(seq):
    return forward_kinematics(seq.skeleton, local_rotations(seq.skeleton, seq), seq.root_position)[1]


@pytest.fixture(scope="module")
def cmu(mocap_dir):
    path = mocap_dir / "07_01.bvh"
    seq = read_bvh(path, trim=False).frames(0, 60)
    return path, world(seq)


@pytest.mark.parametrize("layout", ["lr", "mixamo"])
@pytest.mark.parametrize("unit", ["cm", "inch", "m", "cmu", "mm"])
def test_layouts_read_as_the_cmu_motion_in_any_unit(cmu, layout, unit):
    path, truth = cmu
    seq = parse_bvh(convert(path, layout, unit), trim=False).frames(0, 60)
    assert seq.skeleton.unit_scale == UNITS[unit]
    names = seq.skeleton.names
    assert names[0] == ("Hips" if layout == "lr" else "mixamorig:Hips")  # no joint_Root: the hips are the root
    assert ("UpperLeg_L" if layout == "lr" else "mixamorig:LeftUpLeg") in names
    # Six decimals in the file's unit: 1e-6 m in metres, far less in the other units.
    tol = 3e-6 if unit == "m" else 1e-6
    assert np.abs(world(seq) - truth).max() < tol
    assert np.abs(seq.root_position - truth[:, 0]).max() < tol  # root motion is the hips' motion


def test_position_channels_replace_offsets(cmu):
    # OFFSET lines at 0.7 of the bones while the position channels hold the real lengths: as in
    # Blender's importer the channels move each joint's subtree, the OFFSETs only shape the rest pose.
    path, truth = cmu
    seq = parse_bvh(convert(path, "lr", "cm", offset_scale=0.7), trim=False).frames(0, 60)
    assert np.abs(world(seq) - truth).max() < 1e-6


def _frame_rows(text):
    head, motion = text.split("MOTION\n")
    lines = motion.splitlines()
    rows = np.array([[float(v) for v in ln.split()] for ln in lines[2:]])
    return head + "MOTION\n" + "\n".join(lines[:2]) + "\n", rows


def _join(head, rows):
    return head + "".join(" ".join(f"{v:.6f}" for v in r) + "\n" for r in rows)


def test_rotated_and_moving_helper_roots(cmu):
    path, truth = cmu
    head, rows = _frame_rows(convert(path, "lr", "cm"))
    # A static helper root turned by 90 degrees about Z (columns: joint_Root's X Y Z position, Z Y X rotation).
    turned = rows.copy()
    turned[:, 0:3] = [10.0, 0.0, -5.0]
    turned[:, 3] = 90.0
    seq = parse_bvh(_join(head, turned), trim=False)
    expected = truth @ axis_rotation("Z", np.pi / 2).T + [0.10, 0.0, -0.05]
    assert seq.skeleton.names[0] == "Hips"
    assert np.abs(world(seq)[:60] - expected).max() < 1e-6
    # A moving helper root (a ground marker under the hips), the hips' channels relative to it.
    moving = rows.copy()
    moving[:, 0] = rows[:, 6]
    moving[:, 2] = rows[:, 8]
    moving[:, 6] = 0.0
    moving[:, 8] = 0.0
    seq = parse_bvh(_join(head, moving), trim=False)
    assert seq.skeleton.names[0] == "Hips"
    assert np.abs(world(seq)[:60] - truth).max() < 1e-6


def test_varying_position_channels_are_reported(cmu):
    path, _ = cmu
    head, rows = _frame_rows(convert(path, "lr", "cm"))
    names = [ln.split()[1] for ln in head.splitlines() if ln.strip().startswith(("ROOT", "JOINT"))]
    k = names.index("LowerLeg_L")
    rows[:, 6 * k + 1] += np.linspace(0.0, 2.0, len(rows))  # the shin's head slides by 2 cm
    seq = parse_bvh(_join(head, rows), trim=False)
    note = next(n for n in seq.notes if "vary" in n)
    assert "LowerLeg_L (2)" in note and "median" in note


def test_cmu_files_keep_their_unit(mocap_dir):
    for path in sorted(mocap_dir.glob("*.bvh")):
        assert read_bvh(path).skeleton.unit_scale == UNITS["cmu"], path.name


def test_a_bone_that_changes_length_is_refused_naming_joint_frame_and_line(cmu):
    """Blender's importer would key the shin's head sliding 10 cm; fixed bones cannot: a clear error."""
    from cyclic_motion.core.errors import MocapFormatError

    path, _ = cmu
    text = convert(path, "lr", "cm")
    head, rows = _frame_rows(text)
    names = [ln.split()[1] for ln in head.splitlines() if ln.strip().startswith(("ROOT", "JOINT"))]
    k = names.index("LowerLeg_L")
    rows[:, 6 * k + 1] += np.linspace(0.0, 20.0, len(rows))  # 20 cm over the take: 10 cm from the median
    with pytest.raises(MocapFormatError, match=r"'LowerLeg_L'.*frame (0|316) .*not supported.*Import > Motion Capture") as e:
        parse_bvh(_join(head, rows), path="stretch.bvh", trim=False)
    line = next(i + 1 for i, ln in enumerate(head.splitlines()) if ln.strip() == "JOINT LowerLeg_L")
    assert e.value.path == "stretch.bvh" and e.value.line == line
