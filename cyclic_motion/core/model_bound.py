"""Floors of a clip: errors that no tracker given this model and this skeleton beats by much.

* The model bound (the model floor): the PCA model fitted to the true angles
  (per-cycle coefficients and per-frame phase from
  :meth:`CyclicMotionModel.project`, without the projected sequence's own style
  curve) with the true root; its joints against the true joints give the error
  no tracker using this model can beat by much.
* The mismatch floor: the true motion on the nominal skeleton (the one the
  tracker is given) against the joints of the person rendered, who is another
  size and build (``truth.npz``'s ``subject_*``). A tracker that estimates the
  size can beat it by the part that a global scale explains, not by the rest.
"""

import dataclasses

import numpy as np

from .joints import evaluation_joints
from .kinematics import Kinematics
from .skeleton import Skeleton
from .truth import truth_sequence


def _joints(skeleton, channels, order, angles, root_position, root_rotation):
    ev = evaluation_joints(skeleton)
    kin = Kinematics(skeleton, channels, order, joints=set(ev.joints.tolist()), dtype=np.float64)
    return ev.positions(kin(angles, root_position, root_rotation))


def _subject(seq, truth, skeleton):
    if skeleton == "nominal":
        return seq
    if skeleton != "subject":
        raise ValueError(f"skeleton must be 'nominal' or 'subject', got {skeleton!r}")
    rendered = Skeleton.from_arrays(truth, prefix="subject_skeleton_")
    return seq if rendered is None else dataclasses.replace(seq, skeleton=rendered)


def model_bound(model, truth, skeleton="nominal"):
    """Model-fitted joints and phase of a footage's truth.

    Parameters
    ----------
    model : CyclicMotionModel
    truth : dict
        From :func:`~cyclic_motion.core.truth.read_truth`.
    skeleton : {"nominal", "subject"}
        Pose the fitted angles on the nominal skeleton (the tracker's) or on
        the skeleton of the person rendered (the model floor proper, without
        the size mismatch; the nominal one where the truth has none).

    Returns
    -------
    joints : ndarray, shape (F, 15, 3)
        World, metres.
    phase : ndarray, shape (F,)
        The truth's phase under the model.
    """
    seq = truth_sequence(truth)
    angles, phase = fitted_angles(model, seq)
    seq = _subject(seq, truth, skeleton)
    return _joints(seq.skeleton, model.channels_, seq.rotation_order, angles, seq.root_position,
                   seq.root_rotation), phase


def fitted_angles(model, sequence):
    """The model's fit of a sequence: its angles as the model reproduces them.

    Per-cycle coefficients and per-frame phase (:meth:`CyclicMotionModel.project`,
    without the projected sequence's own style curve), evaluated.

    Returns
    -------
    angles : ndarray, shape (T, m)
        In ``model.channels_`` order.
    phase : ndarray, shape (T,)
    """
    proj = model.project(sequence)
    return model.evaluate(proj["phase"], proj["coeffs"]), proj["phase"]


def mismatch_bound(truth):
    """The true motion on the nominal skeleton: joints, shape (F, 15, 3), world metres.

    Against the truth's ``joints`` (the person rendered) it scores the
    mismatch floor; on footage of the nominal skeleton itself it is the truth.
    """
    seq = truth_sequence(truth)
    return _joints(seq.skeleton, seq.channels, seq.rotation_order, seq.angles, seq.root_position,
                   seq.root_rotation)
