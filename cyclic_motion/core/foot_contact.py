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
#: Metres per second squared.
GRAVITY = 9.81
#: Take-off: the stance root height must fall away faster than this many g (see :func:`flight_step`).
TAKE_OFF_G = 2.0
#: Take-off: the least upward root speed, m/s (a flight of at least 2 v / g = 30 ms; see :func:`flight_step`).
TAKE_OFF_SPEED = 0.15


#: Weight of the newest frame in the vertical speed on the ground (an average over the last frames:
#: the lowest point rolling onto the toes before take-off and switching feet at landing jolts the stance height).
SPEED_BLEND = 0.5


def flight_step(airborne, root_y, velocity, stance_before, stance_after, fps, take_off_g=TAKE_OFF_G,
                blend=SPEED_BLEND, take_off_speed=TAKE_OFF_SPEED):
    """One frame of the flight phase: who is in the air, their root height and vertical speed.

    A runner is either on a foot or falling freely. ``stance_*`` are the root
    heights that would put the lowest foot on the floor under the pose of the
    frame before and of this frame. On the ground the root height follows
    them, so their difference (averaged over the last frames with weight
    ``blend`` for the newest) is the root's vertical speed; it takes off when
    its ballistic continuation (that speed, gravity) would leave the lowest
    foot above the floor, i.e. when the legs fold away faster than
    ``take_off_g`` g pulls the body down (a walk's stance root does not fall
    away faster than g; a runner's toe-off does, by several g), and only while
    rising faster than ``take_off_speed`` (a runner leaves the ground at
    0.4-0.6 m/s; a tracked walker's pose, jittered by the prior's noise, can
    fold for a frame near a foot's change without that speed). In the air
    the root height is ballistic from the particle's own height; it lands
    when its lowest foot would go below the floor, with the speed of its fall
    (the legs absorb it; a speed taken from the landing's jolt of the stance
    height would throw it up again).

    Parameters
    ----------
    airborne : ndarray of bool, shape (N,)
        In the air at the frame before.
    root_y : ndarray, shape (N,)
        Root heights at the frame before (file axes, Y up).
    velocity : ndarray, shape (N,)
        Vertical root speed at the frame before, metres per frame.
    stance_before, stance_after : ndarray, shape (N,)
        Root heights that put the lowest foot on the floor, frames before and now.
    fps : float
    take_off_g : float
    blend : float
    take_off_speed : float
        m/s.

    Returns
    -------
    airborne : ndarray of bool, shape (N,)
    root_y : ndarray, shape (N,)
        This frame's root height for the particles in the air (NaN for those on the ground).
    velocity : ndarray, shape (N,)
        This frame's vertical root speed.
    """
    fall = GRAVITY / float(fps) ** 2                                     # metres per frame per frame
    take_off = ~airborne & (velocity * fps > take_off_speed) & (stance_before + velocity - take_off_g * fall > stance_after)
    v_air = velocity - fall
    ballistic = root_y + v_air
    up = (take_off | airborne) & (ballistic > stance_after)
    ground = (1.0 - blend) * velocity + blend * (stance_after - stance_before)
    return up, np.where(up, ballistic, np.nan), np.where(up | airborne, v_air, ground)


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
    trig : callable, optional
        The compiled cosines and sines of :class:`~.kinematics.Kinematics` (the tracker's).
    place : callable, optional
        A compiled :func:`~.kinematics.place_points` for world points,
        ``place(linear, origin, slots, local, True, out)`` (the tracker's
        ``place_small``); by default place_points' matrix products.
    lowest, planted : callable, optional
        Compiled :meth:`candidates` (``lowest(points, rows, samples)``) and
        :meth:`displacement_from` (``planted(rows, samples, after, forward,
        clearance, out)``) for float32 samples, the same numbers (the
        tracker's ``lowest_samples`` and ``planted_step``); numpy's by default.
    """

    def __init__(self, body, channels, rotation_order="ZYX", compiled=None, place=None, trig=None, lowest=None,
                 planted=None):
        feet = [i for i, n in enumerate(body.names) if n.endswith("foot")]
        if len(feet) != 2:
            raise TrackingError(f"the body needs two feet to plant, it has {len(feet)}")
        self.forward = forward_direction(body.skeleton)
        joints = body.joints[feet]
        self.kinematics = Kinematics(body.skeleton, channels, rotation_order, joints=set(joints.tolist()),
                                     axes=np.eye(3), compiled=compiled, trig=trig)
        self.slots = np.array([self.kinematics.joints.index(int(j)) for j in joints])
        self.local = body.local_points[feet]                          # (2, S, 3)
        self._place = place
        self._local = self.local.astype(self.kinematics.dtype)
        self._lowest, self._planted = lowest, planted

    def points(self, angles, rotation):
        """Feet samples relative to the root, file axes: shape (2 S, 3, N).

        Parameters
        ----------
        angles : ndarray, shape (N, m_s)
        rotation : ndarray, shape (N, 3, 3)
        """
        N = len(angles)
        pose = self.kinematics(angles, np.zeros((N, 3)), root_matrix=rotation)   # root at the origin
        if self._place is None:
            return place_points(pose, self.slots, self.local).reshape(-1, 3, N)
        out = np.empty(self._local.shape + (N,), dtype=pose.linear.dtype)              # (2, S, 3, N)
        self._place(pose.linear, pose.origin, self.slots, self._local, True, out)
        return out.reshape(-1, 3, N)

    @staticmethod
    def lowest(points):
        """Height of the lowest foot sample relative to the root (file axes, Y up), shape (N,).

        Parameters
        ----------
        points : ndarray, shape (2 S, 3, N)
            :meth:`points`.
        """
        return points[:, 1].min(axis=0).astype(np.float64)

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
        return self.displacement_from(self.candidates(before), after, rotation)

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
        d, foot = self._choose(self.candidates(before), after, rotation)
        return foot, d[foot, np.arange(d.shape[1])]

    def candidates(self, points):
        """Each foot's contact candidate, its lowest sample: its row in ``points`` and the sample.

        All that :meth:`displacement` reads of the frame before (the tracker
        keeps these instead of the 2 S samples).

        Parameters
        ----------
        points : ndarray, shape (2 S, 3, N)
            :meth:`points`.

        Returns
        -------
        rows : ndarray of int, shape (2, N)
            Row of ``points`` of each foot's lowest sample (the first of equals).
        lowest : ndarray, shape (2, N, 3), dtype of ``points``
            That sample.
        """
        if self._lowest is not None and points.dtype == np.float32:
            rows = np.empty((2, points.shape[-1]), np.intp)
            lowest = np.empty((2, points.shape[-1], 3), points.dtype)
            self._lowest(np.ascontiguousarray(points), rows, lowest)
            return rows, lowest
        n = np.arange(points.shape[-1])
        S = points.shape[0] // 2
        low = np.argmin(points[:, 1].reshape(2, S, -1), axis=1)             # heights (Y up), (2, S, N)
        rows = low + np.array([[0], [S]])
        return rows, np.stack([points[i, :, n] for i in rows])

    @staticmethod
    def lowest_candidate(lowest):
        """:meth:`lowest` from :meth:`candidates`' samples ``lowest`` (2, N, 3), shape (N,)."""
        return lowest[..., 1].min(axis=0).astype(np.float64)

    def displacement_from(self, candidates, after, rotation):
        """:meth:`displacement` from the frame before's :meth:`candidates`."""
        rows, lowest = candidates
        if self._planted is not None and lowest.dtype == np.float32 and after.dtype == np.float32:
            out = np.empty((after.shape[-1], 3))
            self._planted(np.ascontiguousarray(rows, dtype=np.intp), np.ascontiguousarray(lowest),
                          np.ascontiguousarray(after), np.ascontiguousarray(rotation @ self.forward),
                          np.float32(STANCE_CLEARANCE), out)
            return out
        d, foot = self._choose(candidates, after, rotation)
        return d[foot, np.arange(d.shape[1])]

    def _choose(self, candidates, after, rotation):
        """Each foot's implied displacement (2, N, 3) and the planted foot (N,).

        From the frame before's :meth:`candidates`.
        """
        rows, lowest = candidates
        n = np.arange(after.shape[-1])
        height = lowest[..., 1]                                             # (2, N)
        d = (lowest - np.stack([after[i, :, n] for i in rows])).astype(np.float64)   # (2, N, 3)
        d[..., 1] = 0.0
        forward = rotation @ self.forward                                   # (N, 3)
        ahead = np.einsum("fnk,nk->fn", d, forward)
        ahead[height > height.min(axis=0) + STANCE_CLEARANCE] = -np.inf
        return d, np.argmax(ahead, axis=0)
