"""NPZ sequence files, rotation conversions and resampling."""

import numpy as np
import pytest

from cyclic_motion.core.bvh import read_bvh
from cyclic_motion.core.errors import MocapFormatError, SequenceError
from cyclic_motion.core.mocap_io import read_sequence, write_sequence
from cyclic_motion.core.npz_io import read_npz, write_npz
from cyclic_motion.core.resample import resample
from cyclic_motion.core.rotations import (
    euler_near, euler_to_matrix, matrix_to_euler, matrix_to_quaternion, nan_unwrap, quaternion_to_matrix, rotation_between)
from cyclic_motion.core.sequence import MotionSequence

ORDERS = ["XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"]


@pytest.mark.parametrize("order", ORDERS)
def test_euler_round_trip(order):
    rng = np.random.default_rng(1)
    a = rng.uniform([-3, -1.5, -3], [3, 1.5, 3], (500, 3))
    R = euler_to_matrix(a, order)
    np.testing.assert_allclose(R @ np.swapaxes(R, -1, -2), np.broadcast_to(np.eye(3), R.shape), atol=1e-12)
    np.testing.assert_allclose(matrix_to_euler(R, order), a, atol=1e-9)
    # The composition is R = R_first @ R_second @ R_third.
    from cyclic_motion.core.rotations import axis_rotation
    manual = axis_rotation(order[0], a[:, 0]) @ axis_rotation(order[1], a[:, 1]) @ axis_rotation(order[2], a[:, 2])
    np.testing.assert_allclose(R, manual, atol=1e-12)


@pytest.mark.parametrize("order", ORDERS)
def test_euler_near_keeps_the_branch_and_turns_of_the_reference(order):
    """Angles on either decomposition branch, beyond +-pi too, come back as they were."""
    rng = np.random.default_rng(2)
    a = rng.uniform(-7.0, 7.0, (500, 3))
    a[:250, 1] = rng.uniform(1.7, 3.0, 250)  # middle angle off matrix_to_euler's branch
    R = euler_to_matrix(a, order)
    np.testing.assert_allclose(euler_near(R, order, a), a, atol=1e-9)
    # A small extra turn moves the angles a little, on the same branch.
    tilt = euler_to_matrix(np.array([0.01, -0.01, 0.005]), "XYZ")
    b = euler_near(tilt @ R, order, a)
    np.testing.assert_allclose(euler_to_matrix(b, order), tilt @ R, atol=1e-12)
    near_gimbal = np.abs(np.cos(a[:, 1])) < 0.2
    assert np.abs(b - a)[~near_gimbal].max() < 0.2


def test_quaternions_are_sign_continuous():
    t = np.linspace(0, 4 * np.pi, 200)
    R = euler_to_matrix(np.column_stack([t, 0.3 * np.sin(t), 0 * t]), "ZYX")
    q = matrix_to_quaternion(R)
    np.testing.assert_allclose(quaternion_to_matrix(q), R, atol=1e-12)
    assert np.all(np.sum(q[1:] * q[:-1], axis=1) > 0)


def test_nan_unwrap_steps_over_gaps():
    x = np.deg2rad(np.array([170.0, 179, np.nan, np.nan, -175, -170]))
    out = np.rad2deg(nan_unwrap(x[:, None]))[:, 0]
    assert np.isnan(out[2:4]).all()
    np.testing.assert_allclose(out[[0, 1, 4, 5]], [170, 179, 185, 190])


def test_rotation_between():
    rng = np.random.default_rng(2)
    for _ in range(20):
        a, b = rng.normal(size=3), rng.normal(size=3)
        R = rotation_between(a, b)
        np.testing.assert_allclose(R @ (a / np.linalg.norm(a)), b / np.linalg.norm(b), atol=1e-12)
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    R = rotation_between([1, 0, 0], [-1, 0, 0])
    np.testing.assert_allclose(R @ [1, 0, 0], [-1, 0, 0], atol=1e-12)


def test_npz_round_trip_keeps_nan_and_skeleton(tmp_path, mocap_dir):
    seq = read_bvh(mocap_dir / "07_01.bvh")
    seq.angles[10:20, 3] = np.nan
    seq.angles[50, :] = np.nan
    write_npz(seq, tmp_path / "a.npz")
    back = read_npz(tmp_path / "a.npz")
    np.testing.assert_array_equal(np.isnan(back.angles), np.isnan(seq.angles))
    np.testing.assert_array_equal(np.nan_to_num(back.angles), np.nan_to_num(seq.angles))
    assert back.channels == seq.channels and back.fps == seq.fps
    assert back.skeleton.names == seq.skeleton.names
    np.testing.assert_array_equal(back.skeleton.offsets, seq.skeleton.offsets)
    np.testing.assert_array_equal(back.root_position, seq.root_position)


def test_npz_minimal_keys(tmp_path):
    np.savez(tmp_path / "m.npz", angles=np.zeros((5, 2)), channels=np.array(["A:Xrotation", "A:Yrotation"]), fps=30)
    seq = read_sequence(tmp_path / "m.npz")
    assert seq.n_frames == 5 and seq.skeleton is None and seq.root_position is None


@pytest.mark.parametrize(
    "arrays, message",
    [
        (dict(channels=np.array(["A:Xrotation"]), fps=30), "missing key(s) ['angles']"),
        (dict(angles=np.zeros((3, 2)), channels=np.array(["A:Xrotation"]), fps=30), "2 angle columns but 1 channel"),
        (dict(angles=np.zeros(3), channels=np.array(["A:Xrotation"]), fps=30), "must be 2-D"),
        (dict(angles=np.array([[np.inf]]), channels=np.array(["A:Xrotation"]), fps=30), "infinite value at frame 0"),
        (dict(angles=np.zeros((3, 1)), channels=np.array(["A:Xrotation"]), fps=-1), "fps must be positive"),
        (dict(angles=np.zeros((3, 1)), channels=np.array(["bad"]), fps=30), "is not of the form"),
        (dict(angles=np.array([["a"]]), channels=np.array(["A:Xrotation"]), fps=30), "must be numeric"),
        (dict(angles=np.zeros((3, 1)), channels=np.array(["A:Xrotation"]), fps=30, root_position=np.zeros((2, 3))), "root_position"),
    ],
)
def test_npz_bad_content(tmp_path, arrays, message):
    path = tmp_path / "bad.npz"
    np.savez(path, **arrays)
    with pytest.raises(MocapFormatError) as info:
        read_npz(path)
    assert message in str(info.value) and str(path) in str(info.value)


def test_npz_refuses_pickles_and_garbage(tmp_path):
    path = tmp_path / "p.npz"
    np.savez(path, angles=np.array([{"x": 1}], dtype=object), channels=np.array(["A:Xrotation"]), fps=30)
    with pytest.raises(MocapFormatError, match="pickles"):
        read_npz(path)
    (tmp_path / "g.npz").write_bytes(b"PK\x03\x04 not really a zip")
    with pytest.raises(MocapFormatError, match="not a valid NPZ"):
        read_npz(tmp_path / "g.npz")
    with pytest.raises(MocapFormatError, match="unsupported file type '.txt'"):
        read_sequence(tmp_path / "x.txt")


def test_failed_write_leaves_existing_file(tmp_path, mocap_dir):
    seq = read_bvh(mocap_dir / "07_01.bvh")
    out = tmp_path / "out.bvh"
    out.write_text("precious")
    seq.angles[3, 3] = np.nan  # BVH cannot hold missing values
    with pytest.raises(SequenceError, match="missing values"):
        write_sequence(seq, out)
    assert out.read_text() == "precious"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.bvh"]


def test_resample_120_to_30_takes_every_fourth_frame(mocap_dir):
    seq = read_bvh(mocap_dir / "07_01.bvh")
    seq.angles[9, 0] = np.nan
    r = resample(seq, 30.0)
    assert r.fps == 30.0 and r.n_frames == (seq.n_frames - 1) // 4 + 1
    np.testing.assert_array_equal(r.angles[:, 1], seq.angles[::4, 1])
    np.testing.assert_array_equal(r.root_position, seq.root_position[::4])
    # Frame 8 of the source is kept even though its neighbour 9 is missing.
    assert not np.isnan(r.angles[2, 0])
    half = resample(seq, 240.0)
    np.testing.assert_allclose(half.angles[1, 1], seq.angles[:2, 1].mean())
    assert np.isnan(half.angles[17, 0]) and np.isnan(half.angles[18, 0]) and np.isnan(half.angles[19, 0])


def test_sequence_validation():
    with pytest.raises(SequenceError, match="duplicate channels"):
        MotionSequence(np.zeros((2, 2)), ("A:Xrotation", "A:Xrotation"), 30)
    with pytest.raises(SequenceError, match="infinite value at frame 1"):
        MotionSequence(np.array([[0.0], [np.inf]]), ("A:Xrotation",), 30)
