"""One clip to track (:class:`Problem`), built from arrays or from files.

* From files (:func:`load_problem`): rendered footage (a directory with
  ``truth.npz``: camera, skeleton and the frame-0 pose come from it; nothing
  after frame 0 is read from the truth), or a video / image folder with an
  init file.
* From arrays (:func:`build_problem`, or :func:`load_problem` with the frames
  as an array and the init as a mapping), e.g. from Blender (the armature's
  pose, the scene camera).

An init (file or mapping) has the keys of one frame of ``truth.npz``: ``K``,
``R``, ``t``, ``resolution``, ``skeleton_*``, ``angles`` (m,) or (1, m),
``channels``, ``root_position``, ``root_rotation`` (the file's axes, BVH: Y
up), ``rotation_order``, ``fps``; optional ``floor`` (world Z). Without the
pose (``angles``, ``root_position``, ``root_rotation``) the ``floor`` is
required and the problem's ``start`` is None: the walker search finds it
(:mod:`.walker_search`). The initial
state is that pose projected onto the model plus the stated noise of
:class:`~cyclic_motion.tracking.state.NoiseLevels` (the paper's manual
initialisation); the speed is the model's mean cadence.

Floor height (world Z) for the ground term: the init's ``floor`` if it has
one, else the body's lowest point in the frame-0 pose (a walker has a foot on
the floor in almost every frame).
"""

import os
from dataclasses import dataclass
from typing import Mapping

import numpy as np

from ..core.body import BodyModel
from ..core.camera import PinholeCamera
from ..core.errors import CyclicMotionError, TrackingError
from ..core.kinematics import Kinematics
from ..core.npz_io import load_npz_arrays
from ..core.retarget import BVH_TO_BLENDER
from ..core.rotations import euler_to_matrix
from ..core.skeleton import Skeleton
from ..core.joints import evaluation_joints
from .options import FootageOptions, TrackerOptions
from .frames import FrameSource, scale_intrinsics
from .pose_batch import tracked_channels
from .state import NoiseLevels, initial_state

#: Metres: the frame-0 pose's lowest point must be this near the init's floor (a foot is on it).
FLOOR_TOLERANCE = 0.2

#: Keys every init (or truth.npz) must have: the camera and the frame rate.
INIT_KEYS = ("K", "R", "t", "resolution", "fps")
#: The tracked person's skeleton: with a pose it is required; without one, the model's training
#: skeleton stands in (the body's size S in the state takes up a person of another size).
SKELETON_KEYS = ("channels", "skeleton_names")
#: The frame-0 pose: an init has all of them, or none (the search finds the walker, :mod:`.walker_search`).
POSE_KEYS = ("angles", "root_position", "root_rotation")


@dataclass(frozen=True)
class Problem:
    """One clip to track.

    Parameters
    ----------
    frames : FrameSource
        The clip (greyscale ``frames[t]`` in [0, 1], colour ``frames.colour(t)``),
        at the camera's resolution (scaled by ``K``).
    camera : PinholeCamera
        K at the frames' resolution.
    skeleton : Skeleton
        The tracked person's.
    model : CyclicMotionModel
    start : InitialState
    fps : float
    rotation_order : str
    floor : float or None
        World Z of the floor (needed by the ground term).
    floor_is_lowest : bool
        ``floor`` is the frame-0 pose's lowest point (the init has no floor):
        the body's own lowest point, with no clearance above it
        (:func:`~.terms.ground.contact_height`).
    source : str
        For messages.
    foreground : ForegroundModel, optional
        The clip's foreground, when made already (the walker search's): the
        tracker's terms use it instead of making their own.
    body : str or None
        The body the footage shows when its init says (``render``'s
        ``truth.npz``: ``cylinders``, ``casual``, ...); None for real footage.

    ``start`` is None for an init without a pose (or with ``auto_init``): the
    walker search (:func:`~.walker_search.find_walker`) finds it.
    """

    frames: np.ndarray
    camera: object
    skeleton: object
    model: object
    start: object
    fps: float
    rotation_order: str = "ZYX"
    floor: float = None
    floor_is_lowest: bool = False
    source: str = ""
    foreground: object = None
    body: str = None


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


def _init_arrays(init, source, auto_init=False, model=None):
    """The init as a dict of arrays (from a mapping or an NPZ file), its keys and values checked.

    With ``auto_init`` the pose keys are dropped before anything reads them
    (the search never reads a truth's pose). An init without a pose and
    without a skeleton (the ``camera`` command's file) takes ``model``'s
    training skeleton.
    """
    if isinstance(init, Mapping):
        missing = [k for k in INIT_KEYS if k not in init]
        if missing:
            raise TrackingError(f"{source}: the init lacks keys {missing}")
        arrays, name = dict(init), "init"
    else:
        arrays, name = load_checked(init, INIT_KEYS, "init file"), os.fspath(init)
    if auto_init:
        arrays = {k: v for k, v in arrays.items() if k not in POSE_KEYS}
    missing = [k for k in SKELETON_KEYS if k not in arrays]
    if missing:
        skeleton = getattr(model, "skeleton_", None)
        if has_pose(arrays) or skeleton is None:
            raise TrackingError(f"{name}: the init lacks keys {missing} (the skeleton" +
                                (", which a pose needs)" if has_pose(arrays) else "; the model has none)"))
        arrays.update(skeleton.to_arrays(), channels=np.array(model.channels_, dtype=str),
                      rotation_order=np.array(model.rotation_order_))
    check_init(arrays, name)
    return arrays, name


def has_pose(arrays):
    """The init holds a frame-0 pose (all of :data:`POSE_KEYS`; some but not all is an error of :func:`check_init`)."""
    return all(k in arrays for k in POSE_KEYS)


def _shaped(arrays, key, shape, name):
    """``arrays[key]`` as float64 of ``shape`` (None: any length), finite; TrackingError naming the key otherwise."""
    try:
        a = np.asarray(arrays[key], dtype=np.float64)
    except (TypeError, ValueError):
        raise TrackingError(f"{name}: {key!r} is not numeric") from None
    if a.ndim != len(shape) or any(n is not None and n != m for n, m in zip(shape, a.shape)):
        want = "x".join("m" if n is None else str(n) for n in shape)
        raise TrackingError(f"{name}: {key!r} has shape {a.shape}, expected ({want})")
    if not np.isfinite(a).all():
        raise TrackingError(f"{name}: {key!r} holds non-finite values")
    return a


def check_init(arrays, name="init"):
    """Check an init's camera and pose for consistency (shapes, finite values, a rotation that is one).

    Raises
    ------
    TrackingError
        Naming the key and what is wrong with it.
    """
    K = _shaped(arrays, "K", (3, 3), name)
    if not (K[0, 0] > 0 and K[1, 1] > 0 and np.allclose(K[2], [0, 0, 1])):
        raise TrackingError(f"{name}: 'K' is not a camera matrix (positive focal lengths, last row 0 0 1)")
    R = _shaped(arrays, "R", (3, 3), name)
    if not (np.allclose(R @ R.T, np.eye(3), atol=1e-5) and np.linalg.det(R) > 0):
        raise TrackingError(f"{name}: 'R' is not a rotation matrix (R R^T = I, det R = +1)")
    _shaped(arrays, "t", (3,), name)
    res = _shaped(arrays, "resolution", (2,), name)
    if not (np.all(res >= 1) and np.all(res == np.round(res))):
        raise TrackingError(f"{name}: 'resolution' must be two positive integers (width, height), got {res}")
    fps = _shaped({"fps": np.asarray(arrays["fps"]).reshape(-1)}, "fps", (1,), name)[0]
    if fps <= 0:
        raise TrackingError(f"{name}: 'fps' must be positive, got {fps}")
    if "floor" in arrays:
        _shaped({"floor": np.asarray(arrays["floor"]).reshape(-1)}, "floor", (1,), name)
    given = [k for k in POSE_KEYS if k in arrays]
    if not given:
        # No pose: the search places the walker on the floor, which it must know.
        if "floor" not in arrays:
            raise TrackingError(f"{name}: an init without a pose needs 'floor' (the world Z of the floor, metres; "
                                "the camera command writes 0)")
        return
    if len(given) < len(POSE_KEYS):
        raise TrackingError(f"{name}: the pose is incomplete, {[k for k in POSE_KEYS if k not in arrays]} missing "
                            f"(give all of {list(POSE_KEYS)}, or none to let the tracker find the walker)")
    channels = np.asarray(arrays["channels"]).reshape(-1)
    angles = np.asarray(arrays["angles"])
    if angles.ndim == 2:
        angles = angles[:1]
    _shaped({"angles": angles.reshape(-1)}, "angles", (len(channels),), name)
    for key in ("root_position", "root_rotation"):
        a = np.asarray(arrays[key])
        _shaped({key: a[0] if a.ndim == 2 else a}, key, (3,), name)
    # The root is in the skeleton file's axes (BVH: Y up), the camera in the world's (Z up); a root given in
    # world axes lands below the floor or out of view, and the track would fail without saying why.
    root = np.asarray(arrays["root_position"], dtype=np.float64).reshape(-1, 3)[0]
    cam = (root @ BVH_TO_BLENDER.T) @ R.T + np.asarray(arrays["t"], dtype=np.float64).reshape(3)
    w, h = res
    u, v = (K @ cam)[:2] / cam[2] if cam[2] > 0 else (np.inf, np.inf)
    if not (cam[2] > 0 and -w <= u <= 2 * w and -h <= v <= 2 * h):
        raise TrackingError(f"{name}: 'root_position' {np.round(root, 3).tolist()} is not in front of the camera "
                            "and near its view; it is in the skeleton file's axes (BVH: Y up, metres), the camera "
                            "in the world's (Z up): world = (x, -z, y) of the file's (x, y, z)")


def load_problem(footage, model, init=None, n_frames=None, footage_options=FootageOptions(), noise=None, seed=0,
                 auto_init=False):
    """Read footage and its initialisation.

    Parameters
    ----------
    footage : str or os.PathLike, or ndarray
        Footage directory (``footage.mp4`` or ``frames/``, and ``truth.npz``
        unless ``init`` is given), a video file or image directory, or the
        frames themselves, shape (F, H, W, 3) BGR uint8 (or (F, H, W)).
    model : CyclicMotionModel
    init : str, os.PathLike or mapping, optional
        Init file or its arrays; required when ``footage`` has no ``truth.npz``.
    n_frames : int, optional
    footage_options : FootageOptions
    noise : NoiseLevels
        Initial-state noise (``init_*``).
    seed : int
        Seeds the initialisation noise (``[seed, 2]``), apart from the filter's stream.
    auto_init : bool
        Ignore the init's pose, if it has one (a truth's included): the
        problem's ``start`` is then None, for the search to find.

    Returns
    -------
    Problem

    Raises
    ------
    TrackingError
        No init, unreadable files, channels that do not match the skeleton,
        frames of another size than the camera's.
    """
    footage_options.check()
    in_memory = isinstance(footage, np.ndarray)
    source = "frames" if in_memory else os.fspath(footage)
    if init is None:
        truth = os.path.join(source, "truth.npz") if not in_memory and os.path.isdir(source) else None
        if truth is None or not os.path.isfile(truth):
            raise TrackingError(f"{source}: no truth.npz beside the footage; give an init file (--init)")
        init = truth
    arrays, init_name = _init_arrays(init, source, auto_init, model)
    camera = PinholeCamera.from_arrays(arrays)
    if n_frames is not None and n_frames <= 0:
        raise TrackingError(f"number of frames must be positive, got {n_frames}")
    frames = FrameSource(footage if in_memory else source, n_frames, footage_options.pyramid, footage_options.blur,
                         expected_size=camera.resolution)
    return build_problem(frames, arrays, model, noise=noise, seed=seed, pyramid=footage_options.pyramid,
                         source=source, init_name=init_name)


#: Footage of the tracker's own cylinder body (``render --body cylinders``, the default) wants these
#: person options: its heel-less feet hover 10-25 mm above the floor of its footage, and it has no hair
#: (docs/TRACKING.md, *ground* and *rows*). The defaults are a person's in shoes, with hair.
CYLINDER_FOOTAGE_OPTIONS = {"ground_clearance": 0.025, "hair": 0.0}


def cylinder_footage_note(body, options):
    """A note for footage of the cylinder body tracked with a person's options; else None.

    ``render`` writes the body it dressed the armature in (``body``) into
    ``truth.npz``; real footage has no such key. Nothing is changed: the
    options stay the user's.

    Parameters
    ----------
    body : str or None
        :attr:`Problem.body`.
    options : TrackerOptions

    Returns
    -------
    str or None
    """
    # only while every one of those options is still the default: a user who set one has chosen
    if body != "cylinders" or any(getattr(options, k) != getattr(TrackerOptions, k) for k in CYLINDER_FOOTAGE_OPTIONS):
        return None
    wanted = " ".join(f"--{k.replace('_', '-')} {v:g}" for k, v in CYLINDER_FOOTAGE_OPTIONS.items())
    return (f"note: this footage shows the tracker's own cylinder body (its truth.npz says so), whose heel-less "
            f"feet hover 10-25 mm above its floor and which has no hair; the defaults are a person's in shoes. "
            f"Such footage tracks with {wanted} (docs/TRACKING.md, ground).")


def build_problem(frames, init, model, noise=None, seed=0, pyramid=0, source="frames", init_name="init"):
    """A :class:`Problem` from a clip's frames and an init mapping (:data:`INIT_KEYS`).

    Parameters
    ----------
    frames : FrameSource
        Reduced by ``pyramid`` levels.
    init : mapping of str to array-like
    model : CyclicMotionModel
    noise : NoiseLevels, optional
    seed : int
    pyramid : int
        Levels the frames were reduced by (the camera's K is scaled to match).
    source, init_name : str
        For messages.
    """
    skeleton = Skeleton.from_arrays(init)
    camera = PinholeCamera.from_arrays(init)
    channels = tuple(str(c) for c in np.asarray(init["channels"]).tolist())
    lacking = [c for c in model.channels_ if c not in channels]
    if lacking:
        raise TrackingError(f"{init_name}: the model's channels do not match the footage's skeleton: "
                            f"{len(lacking)} model channels missing, e.g. {lacking[:3]}")
    order = str(np.asarray(init.get("rotation_order", "ZYX")))
    shown = str(np.asarray(init["body"])) if "body" in init else None   # the body render dressed it in
    fps = float(init["fps"])
    if not isinstance(frames, FrameSource):
        frames = FrameSource(np.asarray(frames))
    if len(frames) < 2:
        raise TrackingError(f"{source}: tracking needs at least 2 frames, got {len(frames)}")
    if pyramid:
        h, w = frames.shape[1:]
        camera = PinholeCamera(scale_intrinsics(camera.K, pyramid), camera.R, camera.t, (w, h))
    if not has_pose(init):
        # check_init has made sure of the floor: the search stands the walker on it.
        return Problem(frames=frames, camera=camera, skeleton=skeleton, model=model, start=None, fps=fps,
                       rotation_order=order, floor=float(np.asarray(init["floor"])), source=source, body=shown)
    angles = _first(init["angles"])
    root, root_rot = _first(init["root_position"]), _first(init["root_rotation"])
    lowest = lowest_point(skeleton, channels, angles, root, root_rot, order)
    floor = float(np.asarray(init["floor"])) if "floor" in init else lowest
    if abs(lowest - floor) > FLOOR_TOLERANCE:
        raise TrackingError(f"{init_name}: in the frame-0 pose the body's lowest point is {lowest - floor:+.2f} m from "
                            f"the floor (Z = {floor:.3f}); a walker has a foot on it. Is 'root_position' in the "
                            "skeleton file's axes (BVH: Y up), and 'floor' the world Z (up) of the floor?")
    noise = NoiseLevels() if noise is None else noise
    pose = angles[[channels.index(c) for c in model.channels_]]
    rng = np.random.default_rng([seed, 2])
    body = BodyModel(skeleton)
    wanted = set(body.joints.tolist()) | set(evaluation_joints(skeleton).joints.tolist())
    channels_tracked = tracked_channels(skeleton, model.channels_, wanted)
    start = initial_state(model, pose, root, euler_to_matrix(root_rot, order), fps, noise, rng, channels_tracked)
    return Problem(frames=frames, camera=camera, skeleton=skeleton, model=model, start=start, fps=fps,
                   rotation_order=order, floor=floor, floor_is_lowest="floor" not in init, source=source,
                   body=shown)
