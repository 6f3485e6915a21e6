"""The model bound: the best the eigen-walk model can do on a clip (an error no tracker using it beats by much).

The PCA model fitted to the true angles (per-cycle coefficients and per-frame
phase from :meth:`CyclicMotionModel.project`, without the projected
sequence's own style curve) with the true root; its joints against the true
joints give the error no tracker using this model can beat by much.
"""

import numpy as np

from .joints import evaluation_joints
from .kinematics import Kinematics
from .truth import truth_sequence


def model_bound(model, truth):
    """Model-fitted joints and phase of a footage's truth.

    Parameters
    ----------
    model : CyclicMotionModel
    truth : dict
        From :func:`~cyclic_motion.core.truth.read_truth`.

    Returns
    -------
    joints : ndarray, shape (F, 15, 3)
        World, metres.
    phase : ndarray, shape (F,)
        The truth's phase under the model.
    """
    seq = truth_sequence(truth)
    proj = model.project(seq)
    angles = model.evaluate(proj["phase"], proj["coeffs"])
    ev = evaluation_joints(seq.skeleton)
    kin = Kinematics(seq.skeleton, model.channels_, seq.rotation_order, joints=set(ev.joints.tolist()),
                     dtype=np.float64)
    pose = kin(angles, seq.root_position, seq.root_rotation)
    return ev.positions(pose), proj["phase"]
