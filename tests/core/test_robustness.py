"""Long inputs and determinism of learning."""

import time
import tracemalloc

import numpy as np

from cyclic_motion.core.bvh import read_bvh
from cyclic_motion.core.model import CyclicMotionModel
from cyclic_motion.core.sequence import MotionSequence


def test_a_7000_frame_sequence_learns_in_bounded_time_and_memory():
    rng = np.random.default_rng(11)
    T, m, period = 7000, 19, 123.4
    t = np.arange(T)
    phase = 2 * np.pi * t / period
    angles = np.column_stack([0.4 * np.sin(phase + k) + 0.1 * np.sin(2 * phase + 0.5 * k) for k in range(m)])
    angles += rng.normal(0, 0.01, angles.shape)
    angles[rng.random(angles.shape) < 0.2] = np.nan
    seq = MotionSequence(angles, tuple(f"J{k}:Xrotation" for k in range(m)), 120.0, source="long")
    tracemalloc.start()
    start = time.perf_counter()
    model = CyclicMotionModel(phase_channel="J0:Xrotation").fit([seq])
    seconds = time.perf_counter() - start
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert abs(model.periods_[0] - period) < 1.0
    assert model.converged_
    print(f"7000 frames x {m} angles, 20% missing: {seconds:.2f} s, peak {peak / 1e6:.0f} MB")
    assert seconds < 60 and peak < 1e9


def test_learning_is_bit_identical_across_runs(mocap_dir):
    seqs = [read_bvh(mocap_dir / f"07_0{i}.bvh") for i in (1, 2, 3)]
    a = CyclicMotionModel().fit(seqs).to_dict()
    b = CyclicMotionModel().fit([read_bvh(mocap_dir / f"07_0{i}.bvh") for i in (1, 2, 3)]).to_dict()
    assert a.keys() == b.keys()
    for k in a:
        if k == "skeleton":
            continue
        assert np.array_equal(np.asarray(a[k], dtype=object), np.asarray(b[k], dtype=object)), k
