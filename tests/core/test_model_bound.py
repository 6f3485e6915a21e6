"""The clip floors of core/model_bound on the shipped footage, whose truth the test reads."""

import os

import numpy as np

from cyclic_motion.core.model_bound import mismatch_bound
from cyclic_motion.core.truth import read_truth

FOOTAGE = os.path.join(os.path.dirname(__file__), "..", "..", "sample_scenes", "footage")


def test_the_mismatch_floor_of_a_person_of_the_skeletons_own_size_is_zero():
    truth = read_truth(FOOTAGE)
    assert float(truth["subject_scale"]) == 1.0
    joints = mismatch_bound(truth)
    # The true motion on the nominal skeleton is the rendered person's when they are the same body.
    assert joints.shape == truth["joints"].shape
    assert np.abs(joints - truth["joints"]).max() < 1e-4


def test_a_larger_person_puts_the_mismatch_floor_where_the_scale_says():
    truth = dict(read_truth(FOOTAGE))
    root = truth["joints"][:, :1]
    # Joints of a person 10 % larger about the root: the nominal skeleton is off by 10 % of each
    # joint's distance from the root (with the root's own motion the same).
    truth["joints"] = root + 1.1 * (truth["joints"] - root)
    err = np.linalg.norm(mismatch_bound(truth) - truth["joints"], axis=-1)
    dist = np.linalg.norm(truth["joints"] - root, axis=-1) / 1.1
    np.testing.assert_allclose(err, 0.1 * dist, atol=2e-4)
