"""Levelling a recorded walk: the capture's floor made horizontal.

Motion capture is recorded in the capture volume's axes, whose "up" is rarely
exactly the floor's normal: in the CMU walks the feet's lowest points climb
3-4 cm over a 4 m walk (a tilt of about half a degree). Footage that puts such
a walk over a horizontal floor shows a walker who floats progressively above
it, which no real video does, and which the tracker's floor terms would read
as depth. Footage is therefore rendered from the walk rotated so that the
plane through its foot contacts is horizontal.

The contacts are the body's lowest point in each frame (a walker always has a
foot down). The tilt is a least-squares line through their heights against
their position along the walk's main direction, refitted on its lower half
(the lowest point of a frame rolls from heel to toe and lifts a little in
double support, always upwards). Across the walk the contacts span only a
foot's width or two, too little to measure a tilt: it is left as recorded.
The walk is then turned rigidly about its mean root position; joint angles
are untouched.
"""

import numpy as np

from .errors import SequenceError
from .rotations import euler_near, euler_to_matrix, rotation_between

#: Tilts above this are not a capture's calibration but a slope or stairs, which
#: levelling would distort: such walks are left as they are.
MAX_TILT_DEG = 5.0

#: The least horizontal extent of the contacts (metres) that fixes a tilt.
MIN_EXTENT_M = 0.5


def floor_tilt(lowest, refits=2):
    """The floor plane under a walk's per-frame lowest points.

    Parameters
    ----------
    lowest : ndarray, shape (F, 3)
        Each frame's lowest body point, world axes with Z up, metres.
    refits : int
        Refits on the points at or below the previous fit's median residual.

    Returns
    -------
    normal : ndarray, shape (3,) or None
        Unit upward normal of the fitted plane; None when the points cover too
        little ground to fix a tilt (under :data:`MIN_EXTENT_M`: walking on the
        spot, or fewer than 3 frames).
    residual : ndarray, shape (F,)
        Height of each point above the plane (above the lowest point without one), metres.
    """
    p = np.asarray(lowest, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3:
        raise SequenceError(f"the floor fit needs (F, 3) lowest points, got shape {p.shape}")
    if len(p) < 3:
        return None, p[:, 2] - p[:, 2].min()
    xy = p[:, :2] - p[:, :2].mean(axis=0)
    direction = np.linalg.svd(xy, full_matrices=False)[2][0]
    along = xy @ direction
    if np.ptp(along) < MIN_EXTENT_M:
        return None, p[:, 2] - p[:, 2].min()
    # Only the tilt along the walk: across it the contacts span a foot's width
    # or two, where heel-versus-toe differences of a centimetre would read as
    # degrees.
    design = np.column_stack([along, np.ones(len(p))])
    keep = np.ones(len(p), dtype=bool)
    for _ in range(refits + 1):
        coef, *_ = np.linalg.lstsq(design[keep], p[keep, 2], rcond=None)
        residual = p[:, 2] - design @ coef
        keep = residual <= np.median(residual)
    normal = np.array([-coef[0] * direction[0], -coef[0] * direction[1], 1.0])
    return normal / np.linalg.norm(normal), residual


def levelling(lowest):
    """The world rotation that levels a walk, and what was done.

    Parameters
    ----------
    lowest : ndarray, shape (F, 3)
        See :func:`floor_tilt`.

    Returns
    -------
    rotation : ndarray, shape (3, 3)
        Identity when the walk is not levelled.
    tilt_deg : float
        The tilt removed (0 when not levelled).
    note : str
        For the user: the tilt removed, or why nothing was.
    """
    normal, _ = floor_tilt(lowest)
    if normal is None:
        return np.eye(3), 0.0, "not levelled: the walk covers too little ground to fit a floor"
    tilt = float(np.degrees(np.arccos(np.clip(normal[2], -1.0, 1.0))))
    if tilt > MAX_TILT_DEG:
        return np.eye(3), 0.0, (f"not levelled: the contacts lie on a plane tilted {tilt:.1f} deg "
                                f"(over {MAX_TILT_DEG:g}: a slope or uneven ground)")
    return rotation_between(normal, (0.0, 0.0, 1.0)), tilt, f"levelled: the floor under the feet was tilted {tilt:.2f} deg"


def level_sequence(sequence, world_rotation, axes, pivot):
    """A copy of a sequence rotated rigidly about a point, in world axes.

    Parameters
    ----------
    sequence : MotionSequence
        With root position and rotation (file axes).
    world_rotation : ndarray, shape (3, 3)
        The rotation in world axes.
    axes : ndarray, shape (3, 3)
        ``world = axes @ file``.
    pivot : ndarray, shape (3,)
        File-axes point that stays in place, metres.

    Returns
    -------
    MotionSequence
        Root positions and rotations changed; joint angles untouched.
    """
    if sequence.root_position is None or sequence.root_rotation is None:
        raise SequenceError(f"{sequence.source or 'sequence'}: levelling needs the root's position and rotation")
    Rf = axes.T @ np.asarray(world_rotation, dtype=np.float64) @ axes
    out = sequence.copy()
    out.root_position = (sequence.root_position - pivot) @ Rf.T + pivot
    order = sequence.rotation_order
    # Near the old angles, so that the root's curves stay continuous (Blender interpolates them).
    out.root_rotation = euler_near(Rf @ euler_to_matrix(sequence.root_rotation, order), order,
                                   sequence.root_rotation)
    return out


def rigid_about(rotation, pivot):
    """The homogeneous transform (4, 4) rotating by ``rotation`` (3, 3) about the point ``pivot`` (3,)."""
    out = np.eye(4)
    out[:3, :3] = rotation
    out[:3, 3] = np.asarray(pivot, dtype=np.float64) - rotation @ pivot
    return out
