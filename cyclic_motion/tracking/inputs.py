"""Assemble a tracking :class:`~cyclic_motion.tracking.filter.Problem` from files.

* Rendered footage (a directory with ``truth.npz``): camera, skeleton and the
  frame-0 pose come from ``truth.npz``; the initial state is frame 0's pose
  projected onto the model plus the stated noise of
  :class:`~cyclic_motion.tracking.state.NoiseLevels` (the paper's manual
  initialisation), the speed is the model's mean cadence. Nothing after frame 0
  is read from the truth.
* Other video: an init file with the same keys for one frame (``K``, ``R``,
  ``t``, ``resolution``, ``skeleton_*``, ``angles`` (m,) or (1, m),
  ``channels``, ``root_position``, ``root_rotation``, ``rotation_order``,
  ``fps``; optional ``floor``).

Floor height (world Z) for the ground term: the file's ``floor`` if it has
one, else the body's lowest point in the frame-0 pose — the rendered
scene puts its floor at the body's lowest point, and a walker has a foot on
the floor in almost every frame.
"""

import os

import numpy as np

from ..core.body import BodyModel
from ..core.camera import PinholeCamera
from ..core.errors import CyclicMotionError, TrackingError
from ..core.kinematics import Kinematics
from ..core.npz_io import load_npz_arrays
from ..core.rotations import euler_to_matrix
from ..core.skeleton import Skeleton
from ..core.joints import evaluation_joints
from .filter import Problem
from .pose_batch import tracked_channels
from .frames import read_frames, scale_intrinsics
from .state import NoiseLevels, initial_state

#: Keys an init file (or truth.npz) must have.
INIT_KEYS = ("K", "R", "t", "resolution", "angles", "channels", "root_position", "root_rotation", "fps",
             "skeleton_names")


def load_checked(path, keys, what):
    """Arrays of an NPZ file that must hold ``keys``; TrackingError naming the file otherwise."""
    try:
        arrays = load_npz_arrays(path, what=what)
    except CyclicMotionError as exc:
        raise TrackingError(str(exc)) from exc
    missing = [k for k in keys if k not in arrays]
    if missing:
        raise TrackingError(f"{path}: not a {what}, keys missing: {missing}")
    return arrays


def _first(a):
    a = np.asarray(a, dtype=np.float64)
    return a[0] if a.ndim == 2 else a


def lowest_point(skeleton, channels, angles, root, root_rotation, order):
    """World Z of the body's lowest point in one pose (metres): a vertex of a limb's rims (``BodyModel.rings``)."""
    body = BodyModel(skeleton)
    kin = Kinematics(skeleton, channels, order, joints=set(body.joints.tolist()), dtype=np.float64)
    pose = kin(angles[None], root[None], root_rotation[None])
    return float(body.lowest_height(pose)[0])


def load_problem(footage, model, init=None, n_frames=None, pyramid=0, blur=1.0, noise=None, seed=0):
    """Read footage and its initialisation.

    Parameters
    ----------
    footage : str
        Footage directory (``footage.mp4`` or ``frames/``, and ``truth.npz``
        unless ``init`` is given) or a video file / image directory.
    model : CyclicMotionModel
    init : str, optional
        Init file; required when ``footage`` has no ``truth.npz``.
    n_frames : int, optional
    pyramid : int
        Track on images reduced by this many pyrDown levels.
    blur : float
        Gaussian smoothing of the (reduced) images, pixels.
    noise : NoiseLevels
        Initial-state noise (``init_*``).
    seed : int
        Seeds the initialisation noise (``[seed, 2]``), apart from the filter's stream.

    Returns
    -------
    Problem

    Raises
    ------
    TrackingError
        No init, unreadable files, channels that do not match the skeleton,
        frames of another size than the camera's.
    """
    footage = os.fspath(footage)
    if init is None:
        truth = os.path.join(footage, "truth.npz") if os.path.isdir(footage) else None
        if truth is None or not os.path.isfile(truth):
            raise TrackingError(f"{footage}: no truth.npz beside the footage; give an init file (--init)")
        init = truth
    arrays = load_checked(init, INIT_KEYS, "init file")
    skeleton = Skeleton.from_arrays(arrays)
    camera = PinholeCamera.from_arrays(arrays)
    channels = tuple(str(c) for c in np.asarray(arrays["channels"]).tolist())
    lacking = [c for c in model.channels_ if c not in channels]
    if lacking:
        raise TrackingError(f"{init}: the model's channels do not match the footage's skeleton: "
                            f"{len(lacking)} model channels missing, e.g. {lacking[:3]}")
    order = str(arrays.get("rotation_order", "ZYX"))
    fps = float(arrays["fps"])
    angles = _first(arrays["angles"])
    root, root_rot = _first(arrays["root_position"]), _first(arrays["root_rotation"])
    frames, colour = read_frames(footage, n_frames, pyramid, blur, expected_size=camera.resolution, colour=True)
    if len(frames) < 2:
        raise TrackingError(f"{footage}: tracking needs at least 2 frames, got {len(frames)}")
    if pyramid:
        h, w = frames.shape[1:]
        camera = PinholeCamera(scale_intrinsics(camera.K, pyramid), camera.R, camera.t, (w, h))
    floor = float(arrays["floor"]) if "floor" in arrays else lowest_point(
        skeleton, channels, angles, root, root_rot, order)
    noise = NoiseLevels() if noise is None else noise
    pose = angles[[channels.index(c) for c in model.channels_]]
    rng = np.random.default_rng([seed, 2])
    body = BodyModel(skeleton)
    wanted = set(body.joints.tolist()) | set(evaluation_joints(skeleton).joints.tolist())
    channels_tracked = tracked_channels(skeleton, model.channels_, wanted)
    start = initial_state(model, pose, root, euler_to_matrix(root_rot, order), fps, noise, rng, channels_tracked)
    return Problem(frames=frames, camera=camera, skeleton=skeleton, model=model, start=start, fps=fps,
                   rotation_order=order, floor=floor, source=footage,
                   colour_frames=colour)
