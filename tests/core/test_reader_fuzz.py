"""Property-based tests of the BVH and NPZ readers: on any input they either return a
valid sequence or raise the domain error, quickly, whatever the input claims."""

import io
import time

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cyclic_motion.core.bvh import parse_bvh
from cyclic_motion.core.errors import CyclicMotionError
from cyclic_motion.core.npz_io import read_npz

SMALL_BVH = """HIERARCHY
ROOT Hips
{
\tOFFSET 0 0 0
\tCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation
\tJOINT Thigh
\t{
\t\tOFFSET 1 0 0
\t\tCHANNELS 3 Zrotation Yrotation Xrotation
\t\tEnd Site
\t\t{
\t\t\tOFFSET 0 -40 0
\t\t}
\t}
}
MOTION
Frames: 3
Frame Time: 0.0333333
0 90 0 1 2 3 4 5 6
1 91 0 2 3 4 5 6 7
2 92 0 3 4 5 6 7 8
"""

TOKENS = ["{", "}", "ROOT", "JOINT", "End", "Site", "OFFSET", "CHANNELS", "MOTION", "Frames:", "Frame", "Time:",
          "Xrotation", "Yposition", "3", "6", "-1", "1e308", "nan", "inf", "0.0083333", "\n", "\r\n", "\t", " "]

FUZZ = settings(max_examples=150, deadline=2000, suppress_health_check=[HealthCheck.too_slow])


def _check(text):
    try:
        seq = parse_bvh(text, scale=1.0)
    except CyclicMotionError:
        return
    assert np.isfinite(seq.fps) and seq.fps > 0
    assert seq.angles.shape == (seq.n_frames, len(seq.channels))
    assert not np.isinf(seq.angles).any()


@FUZZ
@given(st.lists(st.sampled_from(TOKENS), max_size=300))
def test_token_soup(tokens):
    _check(" ".join(tokens))


@FUZZ
@given(st.integers(0, len(SMALL_BVH)), st.integers(0, len(SMALL_BVH)), st.text(max_size=40))
def test_mutated_valid_file(a, b, insert):
    a, b = min(a, b), max(a, b)
    _check(SMALL_BVH[:a] + insert + SMALL_BVH[b:])


@FUZZ
@given(st.binary(max_size=2000))
def test_binary_garbage(data):
    _check(data.decode("latin-1"))


def test_hostile_sizes_are_bounded():
    head, motion = SMALL_BVH.split("MOTION")
    # A huge declared frame count allocates nothing: it is a mismatch.
    t = time.perf_counter()
    for text in (
        head + "MOTION\nFrames: 999999999999\nFrame Time: 0.01\n" + "0 " * 12 + "\n",
        "HIERARCHY\n" + "ROOT a\n{\nOFFSET 0 0 0\nCHANNELS 3 Xrotation Yrotation Zrotation\n"
        + "".join(f"JOINT j{i}\n{{\nOFFSET 0 1 0\nCHANNELS 3 Xrotation Yrotation Zrotation\n" for i in range(20000)),
        head + "MOTION\nFrames: 1\nFrame Time: 0.01\n" + "1 " * 2_000_000 + "\n",
    ):
        try:
            parse_bvh(text)
        except CyclicMotionError:
            pass
    assert time.perf_counter() - t < 20.0
    # 20000 nested joints is refused (more than the joint limit) rather than recursed into.


@FUZZ
@given(st.binary(max_size=600))
def test_npz_garbage(tmp_path_factory, data):
    path = tmp_path_factory.mktemp("npz") / "x.npz"
    path.write_bytes(b"PK\x03\x04" + data)
    try:
        read_npz(path)
    except CyclicMotionError:
        pass


@FUZZ
@given(st.dictionaries(st.sampled_from(["angles", "channels", "fps", "root_position", "root_rotation",
                                        "rotation_order", "skeleton_names", "skeleton_parents"]),
                       st.sampled_from([np.zeros((3, 2)), np.array(["A:Xrotation", "A:Yrotation"]), np.float64(30),
                                        np.zeros((3, 3)), np.array("ZYX"), np.array([np.nan, np.inf]),
                                        np.array([-1, 0]), np.zeros(0), np.array(["x"])]), max_size=8))
def test_npz_key_soup(tmp_path_factory, arrays):
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    path = tmp_path_factory.mktemp("npz") / "k.npz"
    path.write_bytes(buf.getvalue())
    try:
        seq = read_npz(path)
    except CyclicMotionError:
        return
    assert seq.angles.shape[1] == len(seq.channels)
