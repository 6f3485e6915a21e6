"""BVH reading and writing: structure, conventions, calibration detection, bad input."""

import numpy as np
import pytest

from cyclic_motion.core.bvh import UNITS, format_bvh, parse_bvh, read_bvh
from cyclic_motion.core.errors import CyclicMotionError, MocapFormatError
from cyclic_motion.core.rotations import euler_to_matrix
from cyclic_motion.core.skeleton import forward_kinematics, local_rotations

CHAIN = """HIERARCHY
ROOT Hips
{
\tOFFSET 0 0 0
\tCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation
\tJOINT Thigh
\t{
\t\tOFFSET 1 0 0
\t\tCHANNELS 3 Xrotation Yrotation Zrotation
\t\tJOINT Shin
\t\t{
\t\t\tOFFSET 0 -40 0
\t\t\tCHANNELS 3 Zrotation Xrotation Yrotation
\t\t\tEnd Site
\t\t\t{
\t\t\t\tOFFSET 0 -40 0
\t\t\t}
\t\t}
\t}
}
MOTION
Frames: {frames}
Frame Time: 0.0333333
"""


def chain(rows):
    return CHAIN.replace("{frames}", str(len(rows))) + "".join(" ".join(map(str, r)) + "\n" for r in rows)


def walkish(n=40, seed=0):
    """Smooth, non-zero frames: root moving, joints swinging."""
    rng = np.random.default_rng(seed)
    t = np.arange(n)
    rows = np.column_stack(
        [t * 0.5, 90 + np.sin(t / 5), np.zeros(n), 3 * np.sin(t / 7), np.zeros(n), np.zeros(n)]
        + [20 * np.sin(t / 6 + k) + rng.normal(0, 0.1, n) for k in range(6)]
    )
    return rows


def test_cmu_walk_structure(mocap_dir):
    seq = read_bvh(mocap_dir / "07_01.bvh")
    sk = seq.skeleton
    assert sk.n_joints == 31 and sk.names[0] == "Hips"
    # "Frame Time: .0083333" means 120 fps, not 120.0048.
    assert seq.n_channels == 30 * 3 and seq.fps == 120.0
    assert seq.channels[:3] == ("LHipJoint:Zrotation", "LHipJoint:Yrotation", "LHipJoint:Xrotation")
    assert seq.rotation_order == "ZYX"
    # 317 frame lines, the first a calibration T-pose.
    assert seq.n_frames == 316 and any("calibration" in n for n in seq.notes)
    assert sk.unit_scale == pytest.approx(UNITS["cmu"])
    # Metres: the hips of a walking adult are 0.8-1.1 m above the floor.
    assert 0.8 < np.median(seq.root_position[:, 1]) < 1.1
    assert np.isfinite(seq.angles).all()


def test_calibration_frames_are_detected_not_counted(mocap_dir):
    # 07_12 has a T-pose and then an all-zero frame; 131_01 has neither.
    seq = read_bvh(mocap_dir / "07_12.bvh")
    assert seq.n_frames == 264 - 2
    assert not np.all(seq.angles[0] == 0)
    raw = read_bvh(mocap_dir / "07_12.bvh", trim=False)
    assert raw.n_frames == 264 and np.isnan(raw.angles[1]).all()
    seq131 = read_bvh(mocap_dir / "131_01.bvh")
    assert seq131.n_frames == 994


def test_synthetic_calibration_and_interior_zero_frames():
    rows = walkish(40)
    tpose = np.zeros(12)
    tpose[6] = 80.0  # a hand-typed pose: a jump from the motion
    zero = np.zeros(12)
    body = rows.copy()
    body[20] = 0.0  # dropout in the middle: missing, not trimmed
    text = chain([tpose, zero] + list(body) + [zero])
    seq = parse_bvh(text, scale=1.0)
    assert seq.n_frames == 40
    assert np.isnan(seq.angles[20]).all() and not np.isnan(np.delete(seq.angles, 20, 0)).any()
    assert np.allclose(seq.root_position[0], body[0, :3])
    untrimmed = parse_bvh(text, scale=1.0, trim=False)
    assert untrimmed.n_frames == 43


def test_line_endings_and_tabs_do_not_matter():
    text = chain(walkish(12))
    base = parse_bvh(text, scale=1.0)
    for variant in (text.replace("\n", "\r\n"), text.replace("\n", "\r"),
                    "".join(l + ("\r\n" if i % 2 else "\n") for i, l in enumerate(text.split("\n"))),
                    text.replace("\t", "    ").replace(" ", "\t")):
        other = parse_bvh(variant, scale=1.0)
        assert other.channels == base.channels
        np.testing.assert_array_equal(other.angles, base.angles)


def test_mixed_line_endings_real_file(mocap_dir):
    raw = (mocap_dir / "131_01.bvh").read_bytes()
    assert b"\r\n" in raw and raw.count(b"\r\n") < raw.count(b"\n")
    seq = read_bvh(mocap_dir / "131_01.bvh")
    assert seq.skeleton.names[2] == "LeftHip" and seq.n_channels == 90


def test_channel_order_is_read_per_joint_and_composes_bvh_style():
    rows = walkish(5)
    seq = parse_bvh(chain(rows), scale=1.0, trim=False)
    assert seq.channels == ("Thigh:Xrotation", "Thigh:Yrotation", "Thigh:Zrotation",
                            "Shin:Zrotation", "Shin:Xrotation", "Shin:Yrotation")
    assert seq.skeleton.orders == ("ZYX", "XYZ", "ZXY")
    # The shin's end, computed by hand: R_root R_thigh (offset_shin + R_shin offset_end).
    r = np.deg2rad(rows[2])
    R_root = euler_to_matrix(r[3:6], "ZYX")
    R_thigh = euler_to_matrix(r[6:9], "XYZ")
    R_shin = euler_to_matrix(r[9:12], "ZXY")
    shin = rows[2, :3] + R_root @ np.array([1.0, 0, 0])
    foot = shin + R_root @ R_thigh @ np.array([0, -40.0, 0])
    G, P = forward_kinematics(seq.skeleton, local_rotations(seq.skeleton, seq), seq.root_position)
    np.testing.assert_allclose(P[2, 2], foot, atol=1e-9)
    end = foot + G[2, 2] @ np.array([0, -40.0, 0])
    np.testing.assert_allclose(end, foot + R_root @ R_thigh @ R_shin @ np.array([0, -40.0, 0]), atol=1e-9)


def test_angles_are_unwrapped_radians():
    rows = walkish(6)
    rows[:, 6] = [170, 178, -176, -168, -160, -150]  # crosses +-180
    seq = parse_bvh(chain(rows), scale=1.0, trim=False)
    np.testing.assert_allclose(np.rad2deg(seq.angles[:, 0]), [170, 178, 184, 192, 200, 210], atol=1e-9)


def test_unit_detection_and_explicit_scale():
    rows = walkish(5)
    # The rule: the median length along the bones from the root to a leaf's tip is about 1 m.
    # The chain's only leaf is 1 + 40 + 40 = 81 units from the root: 0.81 m in cm, 2.06 m in inch.
    seq = parse_bvh(chain(rows))
    assert seq.skeleton.unit_scale == UNITS["cm"]
    assert "length unit detected as cm" in " ".join(seq.notes)
    seq_m = parse_bvh(chain(rows), scale=0.01)
    np.testing.assert_allclose(seq_m.skeleton.offsets[2], [0, -0.4, 0])
    np.testing.assert_allclose(seq_m.root_position[:, 0], rows[:, 0] * 0.01)


def test_writer_round_trip(tmp_path, mocap_dir):
    seq = read_bvh(mocap_dir / "131_01.bvh")
    text = format_bvh(seq)
    back = parse_bvh(text, scale=seq.skeleton.unit_scale, trim=False)
    assert back.channels == seq.channels and back.skeleton.names == seq.skeleton.names
    np.testing.assert_allclose(back.angles, seq.angles, atol=1e-7)
    np.testing.assert_allclose(back.root_position, seq.root_position, atol=1e-7)
    np.testing.assert_allclose(back.skeleton.offsets, seq.skeleton.offsets, atol=1e-7)


def _good():
    return chain(walkish(4))


BAD = [
    ("truncated", lambda: _good()[: len(_good()) // 2], "truncated"),
    ("truncated-motion", lambda: "\n".join(_good().splitlines()[:-2]) + "\n", "truncated: 'Frames: 4' but only 2"),
    ("wrong-count", lambda: _good().replace("\n0.0 ", "\n0.0 1.0 ", 1), "values, the hierarchy has 12 channels"),
    ("non-numeric", lambda: _good()[: _good().rindex("\n", 0, -1)] + "\n" + " ".join(["1"] * 11 + ["abc"]) + "\n", "non-numeric value 'abc'"),
    ("frames-more", lambda: _good() + " ".join(["1"] * 12) + "\n", "more frame lines than 'Frames: 4'"),
    ("unknown-channel", lambda: _good().replace("Zrotation Xrotation Yrotation", "Zrotation Xrotation Wrotation"), "unknown channel 'Wrotation'"),
    ("empty-motion", lambda: CHAIN.replace("{frames}", "0"), "empty MOTION section"),
    ("no-frame-lines", lambda: CHAIN.replace("{frames}", "3"), "empty MOTION section (no frame lines)"),
    ("frame-time", lambda: _good().replace("Frame Time: 0.0333333", "Frame Time: 0"), "Frame Time must be positive"),
    ("no-hierarchy", lambda: "MOTION\nFrames: 1\n", "first line must be HIERARCHY"),
    ("unbalanced", lambda: _good().replace("}\nMOTION", "MOTION"), "missing '}'"),
    ("no-offset", lambda: _good().replace("\t\tOFFSET 1 0 0\n", ""), "has no OFFSET"),
    ("inf", lambda: _good()[: _good().rindex("\n", 0, -1)] + "\n" + " ".join(["1"] * 11 + ["inf"]) + "\n", "not finite"),
]


@pytest.mark.parametrize("name, make, message", BAD, ids=[b[0] for b in BAD])
def test_bad_input_names_file_and_line(tmp_path, name, make, message):
    path = tmp_path / f"{name}.bvh"
    path.write_text(make())
    with pytest.raises(MocapFormatError) as info:
        read_bvh(path)
    text = str(info.value)
    assert message in text
    assert str(path) in text
    if name not in ("empty-motion",):
        assert info.value.line is not None and f"line {info.value.line}" in text


def test_bad_files_on_disk(tmp_path):
    with pytest.raises(MocapFormatError, match="file not found"):
        read_bvh(tmp_path / "missing.bvh")
    garbage = tmp_path / "garbage.bvh"
    garbage.write_bytes(bytes(range(256)) * 10)
    with pytest.raises(MocapFormatError, match="binary"):
        read_bvh(garbage)
    empty = tmp_path / "empty.bvh"
    empty.write_text("")
    with pytest.raises(MocapFormatError, match="empty file"):
        read_bvh(empty)
    with pytest.raises(MocapFormatError, match="directory"):
        read_bvh(tmp_path)
    assert issubclass(MocapFormatError, CyclicMotionError)


def test_line_number_points_at_the_bad_line(tmp_path):
    lines = _good().splitlines()
    bad_line = len(lines) - 2  # 0-based index of the second-to-last frame line
    lines[bad_line] = lines[bad_line] + " 7"
    path = tmp_path / "x.bvh"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(MocapFormatError) as info:
        read_bvh(path)
    assert info.value.line == bad_line + 1


def test_calibration_trimmed_off_a_motion_read_untrimmed(mocap_dir):
    """A motion that kept its calibration frames (as Blender's importer keys them) loses the same frames."""
    from cyclic_motion.core.bvh import trim_calibration

    trimmed, raw = read_bvh(mocap_dir / "07_12.bvh"), read_bvh(mocap_dir / "07_12.bvh", trim=False)
    again = trim_calibration(raw)   # a T-pose, then a frame of zeros (missing)
    assert again.n_frames == trimmed.n_frames == raw.n_frames - 2 and any("calibration" in n for n in again.notes)
    np.testing.assert_array_equal(again.angles, trimmed.angles)
    seq131 = read_bvh(mocap_dir / "131_01.bvh")
    assert trim_calibration(seq131) is seq131
