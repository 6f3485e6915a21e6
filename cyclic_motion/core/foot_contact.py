"""Foot contact: the root displacement that keeps the stance foot planted.

Shared by the tracker's dynamics (:mod:`cyclic_motion.tracking.state`) and the
eigen-walk synthesis (:mod:`.root_travel`): both move the root by what the
legs do, frame by frame, instead of by a stride of its own. Poses are root
relative, file axes (Y up), from :class:`~.kinematics.Kinematics`.
"""

import numpy as np

from .body import LIMB_SPECS
from .errors import TrackingError
from .kinematics import Kinematics, place_points

#: The body's two feet alone (left, right): all a foot contact needs, and on a rig
#: without arms or head the only limbs that can be built.
FOOT_SPECS = tuple(spec for spec in LIMB_SPECS if spec.name.endswith("foot"))


def forward_direction(skeleton):
    """Unit horizontal forward direction of the rest pose, file axes (Y up).

    The toes point forward: the mean horizontal offset of the toe bones from
    the feet (CMU: +Z).

    Returns
    -------
    ndarray, shape (3,)
    """
    toes = [j for j, n in enumerate(skeleton.names) if "toe" in n.lower()]
    if not toes:
        return np.array([0.0, 0.0, 1.0])
    v = skeleton.offsets[toes].sum(axis=0)
    v[1] = 0.0
    n = np.linalg.norm(v)
    return v / n if n > 1e-9 else np.array([0.0, 0.0, 1.0])


#: Metres: a foot higher than this above the other foot's lowest point is in swing.
STANCE_CLEARANCE = 0.03


class FootContact:
    """Root displacement that keeps the stance foot's contact point where it was.

    A walker's stance foot does not slide: between two frames the root moves
    by what the legs' motion implies, not by a free stride. At frame t - 1 the
    lowest of the feet's surface samples is the contact point; its position
    relative to the root (file axes, Y up) at frame t - 1 minus its position at
    frame t under the new pose is the root's horizontal displacement (see
    :meth:`displacement` for which foot is the stance foot). A
    rolling foot's contact point moves along the sole, but the material point
    in contact is at rest, so taking the lowest point afresh every frame follows
    the roll. Stride and walking direction then come from the pose (leg swing,
    pelvis rotation) instead of from the model's training stride, which for a
    new subject can be far off (subject 05 walks 0.96 m per cycle, the subject-07
    model 1.45 m scaled by leg length).

    Parameters
    ----------
    body : BodyModel
        The tracked person's body; its limbs named ``*foot`` are the feet.
    channels : sequence of str
        Angle channels of the poses (:func:`tracked_channels`).
    rotation_order : str
    compiled : callable, optional
        The compiled chain loop of :class:`~.kinematics.Kinematics` (the tracker's).
    """

    def __init__(self, body, channels, rotation_order="ZYX", compiled=None):
        feet = [i for i, n in enumerate(body.names) if n.endswith("foot")]
        if len(feet) != 2:
            raise TrackingError(f"the body needs two feet to plant, it has {len(feet)}")
        self.forward = forward_direction(body.skeleton)
        joints = body.joints[feet]
        self.kinematics = Kinematics(body.skeleton, channels, rotation_order, joints=set(joints.tolist()),
                                     axes=np.eye(3), compiled=compiled)
        self.slots = np.array([self.kinematics.joints.index(int(j)) for j in joints])
        self.local = body.local_points[feet]                          # (2, S, 3)

    def points(self, angles, rotation):
        """Feet samples relative to the root, file axes: shape (2 S, 3, N).

        Parameters
        ----------
        angles : ndarray, shape (N, m_s)
        rotation : ndarray, shape (N, 3, 3)
        """
        N = len(angles)
        pose = self.kinematics(angles, np.zeros((N, 3)), root_matrix=rotation)   # root at the origin
        return place_points(pose, self.slots, self.local).reshape(-1, 3, N)

    def displacement(self, before, after, rotation):
        """Horizontal root displacement keeping the contact point fixed, file axes, shape (N, 3).

        Each foot's lowest sample at t - 1 is its contact candidate. Of the
        feet within :data:`STANCE_CLEARANCE` of the lower one, the stance foot is
        the one that carries the body forward (the largest forward component of
        the implied displacement): in swing a foot passes within a centimetre or
        two of the floor, and taking it as planted would push the root
        backwards by the swing speed.

        Parameters
        ----------
        before, after : ndarray, shape (2 S, 3, N)
            :meth:`points` of the same particles at frames t - 1 and t.
        rotation : ndarray, shape (N, 3, 3)
            Root rotations at t (file axes): the forward direction.
        """
        d, foot = self._candidates(before, after, rotation)
        return d[foot, np.arange(d.shape[1])]

    def stance(self, before, after, rotation):
        """Which foot :meth:`displacement` plants, and that displacement.

        Parameters
        ----------
        before, after, rotation
            As :meth:`displacement`.

        Returns
        -------
        foot : ndarray of int, shape (N,)
            0 for the body's first foot limb (left), 1 for the second.
        step : ndarray, shape (N, 3)
            :meth:`displacement`.
        """
        d, foot = self._candidates(before, after, rotation)
        return foot, d[foot, np.arange(d.shape[1])]

    def _candidates(self, before, after, rotation):
        """Each foot's implied displacement (2, N, 3) and the planted foot (N,)."""
        n = np.arange(before.shape[-1])
        S = before.shape[0] // 2
        h = before[:, 1].reshape(2, S, -1)                                  # heights (Y up), (2, S, N)
        low = np.argmin(h, axis=1)                                          # (2, N)
        height = np.take_along_axis(h, low[:, None], axis=1)[:, 0]          # (2, N)
        idx = low + np.array([[0], [S]])
        d = np.stack([before[i, :, n] - after[i, :, n] for i in idx]).astype(np.float64)   # (2, N, 3)
        d[..., 1] = 0.0
        forward = rotation @ self.forward                                   # (N, 3)
        ahead = np.einsum("fnk,nk->fn", d, forward)
        ahead[height > height.min(axis=0) + STANCE_CLEARANCE] = -np.inf
        return d, np.argmax(ahead, axis=0)
