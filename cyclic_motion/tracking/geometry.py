"""The tracked body's geometry for N particles: poses, surface samples, limb axes, extremes, joints.

:class:`BodyGeometry` is what the engine and every observation term share:
it is built once per clip from the body model, the tracked channels and the
camera, and turns a batch of poses into the measurements the terms read.
The per-point work runs in the compiled kernels (:mod:`.kernels`); the numpy
functions of :mod:`.pose_batch` and :mod:`.likelihood` stay the reference the
tests compare them with.

Arrays are N-last: (L, S, N) for points, (L, N) per limb, (N,) per particle.
"""

import numpy as np

from ..core.body import BodyModel
from ..core.errors import TrackingError
from ..core.joints import evaluation_joints
from ..core.kinematics import Kinematics
from .kernels import place_small, pose_chain, rim_extremes, scale_about_root, sincos, surface_samples
from ..core.kinematics import place_points
from .pose_batch import SurfacePlacer, place_facing, tracked_channels

#: A limb at least this many pixels wide in the image (its mean diameter at its middle's depth,
#: at the last estimate) is sampled with half of ``n_points`` (:meth:`BodyGeometry.fit_points`).
WIDE_LIMB_PX = 20.0


def world_up(R, t):
    """World Z (up) in camera coordinates and its offset: ``Z = up . p - offset`` for camera points ``p``.

    Parameters
    ----------
    R, t : ndarray
        World-to-camera rotation (3, 3) and translation (3,).

    Returns
    -------
    up : ndarray, shape (3,), float32
    offset : float
    """
    R = np.asarray(R, dtype=np.float64)
    # Z_world = (R^T (p - t))_z = R[:, 2] . p - R[:, 2] . t
    return R[:, 2].astype(np.float32), float(np.asarray(t, dtype=np.float64) @ R[:, 2])


class BodyGeometry:
    """Poses and measurements of the tracked body for batches of particles.

    Parameters
    ----------
    skeleton : Skeleton
        The tracked person's.
    model_channels : sequence of str
        The model's channels (the tracked ones are those that move the body's
        limbs and the evaluation joints: :func:`~.pose_batch.tracked_channels`).
    camera : PinholeCamera
        At the frames' resolution.
    rotation_order : str
        Of the root rotation.
    n_points : int
        Surface samples per limb, at most: a limb wide in the image takes
        half of them (:meth:`fit_points`).

    Attributes
    ----------
    body : BodyModel
    channels : tuple of str
        The tracked channels, in model channel order.
    names : list of str
        Limb names, L of them.
    feet : ndarray of int
        Limbs named ``*foot``.
    rim_limbs : ndarray of int
        The feet, then the head: the limbs whose rims (the rendered mesh's
        extreme vertices) give the body's extremes.
    few_points : int
        A wide limb's surface samples (half of ``n_points``).
    limb_points : ndarray of int, shape (L,)
        Each limb's surface samples in use (:meth:`fit_points`), at most ``n_points``.
    """

    def __init__(self, skeleton, model_channels, camera, rotation_order="ZYX", n_points=30):
        self.body = body = BodyModel(skeleton, n_points=n_points)
        self.camera = camera
        self.eval_joints = evaluation_joints(skeleton)
        wanted = set(body.joints.tolist()) | set(self.eval_joints.joints.tolist())
        self.channels = tracked_channels(skeleton, model_channels, wanted)
        self.rotation_order = rotation_order
        self.kinematics = Kinematics(skeleton, self.channels, rotation_order, joints=wanted, compiled=pose_chain,
                                     trig=sincos)
        self.R = np.asarray(camera.R, dtype=np.float64)
        self.t = np.asarray(camera.t, dtype=np.float64)
        posed = self.kinematics.joints  # the slots of a PoseBatch
        self.root_slot = posed.index(0)
        self.slots = np.array([posed.index(int(j)) for j in body.joints])
        self.eval_slots = np.array([posed.index(int(j)) for j in self.eval_joints.joints])
        self.axis_local = np.array([[lb.origin, lb.to_bone(np.array([0.0, 0.0, lb.length]))] for lb in body.limbs])
        self.names = list(body.names)
        self.n_limbs, self.n_points = len(body.limbs), body.n_points
        self.radii = np.array([lb.radii[:, 0] for lb in body.limbs])     # lateral semi-axes (L, 2)
        self.placer = SurfacePlacer(self.slots, body.local_points, body.local_normals, self.R, self.t, camera.K)
        # The half count's points: their own even spread over each limb (not the first half of the full set).
        self.few_points = max(self.n_points // 2, 4)
        few = BodyModel(skeleton, n_points=self.few_points)
        pad = ((0, 0), (0, self.n_points - self.few_points), (0, 0))
        few_placer = SurfacePlacer(self.slots, np.pad(few.local_points, pad), np.pad(few.local_normals, pad),
                                   self.R, self.t, camera.K)
        self._point_sets = ((self.placer.lp, self.placer.ln), (few_placer.lp, few_placer.ln))
        self.fit_points(None)
        self.feet = np.array([i for i, n in enumerate(self.names) if n.endswith("foot")])
        # The feet's lowest height and image row and the head's highest row come from their rims,
        # the rendered limbs' extreme points: the lowest surface sample sits 0.6-1.4 px above the
        # foreground's edge. The kernel takes all three extremes over all these rims; for an
        # upright body the lowest point and row are then a foot's and the highest row the head's.
        head = [self.names.index("head")] if "head" in self.names else []
        self.rim_limbs = np.append(self.feet, head).astype(int)
        self.rims = np.stack([body.rings(i) for i in self.rim_limbs]).astype(np.float32)
        up, self.up_offset = world_up(self.R, self.t)
        self.up = up
        # The height is linear in K p too: (K^-T up) . (K p) (the placer folds K into the points).
        self.up_K = (np.linalg.inv(np.asarray(camera.K, np.float64)).T @ up).astype(np.float32)

    def fit_points(self, axes, scale=1.0):
        """Set each limb's number of surface samples from its image width at one pose (``axes``; None: all of them).

        A limb at least :data:`WIDE_LIMB_PX` wide takes :attr:`few_points`,
        the others :attr:`n_points`. Eq. (5) reads a limb's mean squared
        residual, so the count sets the term's noise, not its scale: on
        640x480 footage (limbs 13-63 px wide) 15 points tracked as well as 30,
        while on an 80x60 loop (limbs a few pixels wide) 15 for every limb lost
        the walker (docs/TRACKING.md, Speed).

        Parameters
        ----------
        axes : ndarray, shape (L, 2, 3), or None
            Limb axis ends in camera coordinates (:meth:`axes` of one pose).
        scale : float
            That pose's body scale (the radii are S times the skeleton's).
        """
        if axes is None:
            wide = np.zeros(self.n_limbs, dtype=bool)
        else:
            axes = np.asarray(axes, dtype=np.float64)
            depth = 0.5 * (axes[:, 0, 2] + axes[:, 1, 2])
            width = 2.0 * float(self.camera.K[0, 0]) * scale * self.radii.mean(axis=1) / np.maximum(depth, 1e-3)
            wide = (width >= WIDE_LIMB_PX) & (depth > 0)
        self.limb_points = np.where(wide, self.few_points, self.n_points).astype(np.int64)
        (lp, ln), (few_lp, few_ln) = self._point_sets
        self._lp = np.ascontiguousarray(np.where(wide[:, None, None], few_lp, lp))
        self._ln = np.ascontiguousarray(np.where(wide[:, None, None], few_ln, ln))

    def body_points(self, stride):
        """Surface samples the silhouette's body side sums over: every ``stride``-th of each limb's in use."""
        return int(sum(len(range(0, int(c), stride)) for c in self.limb_points))

    @property
    def has_head(self):
        """The body has a head limb (the head row's extreme)."""
        return len(self.rim_limbs) > len(self.feet)

    def pose(self, angles, root_position, root_matrix, scale=None):
        """Forward kinematics of N poses.

        Parameters
        ----------
        angles : ndarray, shape (N, m_s)
            Tracked channels.
        root_position : ndarray, shape (N, 3)
            File axes, metres.
        root_matrix : ndarray, shape (N, 3, 3)
            Root rotation (file axes).
        scale : ndarray, shape (N,), optional
            The body's global scale S: every bone S times the skeleton's,
            about the root (the person's size against the skeleton's).

        Returns
        -------
        PoseBatch
            With ``scale``, its linear maps are S times rotations.
        """
        # Straight from the matrices: no Euler round trip (and no gimbal lock).
        pose = self.kinematics(angles, root_position, root_matrix=root_matrix)
        if scale is not None:
            # In place: linear maps times S, origins S (o - root) + root (compiled, the same numbers as numpy's).
            scale_about_root(pose.linear, pose.origin, self.root_slot, np.asarray(scale, dtype=pose.linear.dtype))
        return pose

    def _world(self, pose, slots, local):
        """:func:`place_points` in world coordinates for small groups, compiled (:func:`~.kernels.place_small`).

        Returns an array of shape (G, P, 3, N).
        """
        local = np.asarray(local, dtype=pose.linear.dtype)
        out = np.empty(local.shape[:2] + (3, pose.n_poses), dtype=pose.linear.dtype)
        place_small(pose.linear, pose.origin, np.asarray(slots), local, True, out)
        return out

    def joints(self, pose):
        """World evaluation joints, shape (15, 3, N)."""
        return self._world(pose, self.eval_slots, self.eval_joints.local[:, None, :])[:, 0]

    def axes(self, pose):
        """Limb axis ends in camera coordinates, shape (L, 2, 3, N) (:func:`place_points`' arithmetic)."""
        dt = pose.linear.dtype
        out = np.matmul(np.asarray(self.R, dtype=dt), self._world(pose, self.slots, self.axis_local))
        out += np.asarray(self.t, dtype=dt)[:, None]
        return out

    def place(self, angles, root, rotation):
        """Camera-coordinate surface geometry of N poses, for analysis and tests (the weighing uses :meth:`surface`).

        Every limb's ``n_points`` samples, whatever :attr:`limb_points` holds.

        Returns
        -------
        points : ndarray, shape (L, S, 3, N)
        facing : ndarray of bool, shape (L, S, N)
        axes : ndarray, shape (L, 2, 3, N)
        pose : PoseBatch
        """
        pose = self.pose(angles, root, rotation)
        points, facing = place_facing(pose, self.slots, self.body.local_points, self.body.local_normals,
                                      self.R, self.t)
        return points, facing, self.axes(pose), pose

    def rim_points(self, pose, limbs):
        """The rims of the rim limbs ``limbs`` (indices into :attr:`rim_limbs`) in camera coordinates, (k, R, 3, N)."""
        limbs = np.atleast_1d(limbs)
        return place_points(pose, self.slots[self.rim_limbs[limbs]], self.rims[limbs], self.R, self.t)

    def heights(self, points):
        """World heights (Z) of camera-coordinate points (..., 3, N): shape (..., N) (the reference of :meth:`extremes`)."""
        return np.einsum("k,...kn->...n", self.up, points) - self.up_offset

    def extremes(self, pose):
        """The body's extremes over the rims of :attr:`rim_limbs` (:func:`~.kernels.rim_extremes`).

        Returns
        -------
        low : ndarray, shape (N,)
            World height (Z) of the lowest point (a foot's).
        row, top : ndarray, shape (N,)
            Image rows of the lowest (a foot's) and the highest point (the head's).
        """
        pl, n = self.placer, pose.n_poses
        low, row, top = np.empty(n), np.empty(n), np.empty(n)
        rim_extremes(pose.linear, pose.origin, self.slots[self.rim_limbs], self.rims, pl.KR, pl.Kt[:, 0],
                     self.up_K, low, row, top)
        low -= self.up_offset
        return low, row, top

    def surface(self, image, pose, now, prev=None, cols=None, distance=None, cap=0.0, stride=1, scale=None, at=0):
        """The surface samples of ``pose`` in ``image``: :func:`~.kernels.surface_samples`.

        Parameters
        ----------
        image : ndarray, shape (H, W), float32
        pose : PoseBatch
            n poses.
        now : tuple of ndarray, shape (L, S, N_all)
            ``(values, visible)`` to fill with the samples at columns ``at``
            to ``at + n`` (a limb's points beyond :attr:`limb_points` not
            visible): a block's particles write into the frame's arrays.
        prev : tuple of ndarray, shape (L, S, N_prev), optional
            The previous frame's samples to compare with, at columns ``cols`` (n,).
        cols : ndarray of int, shape (n,), optional
        distance : ndarray, shape (H, W), float32, optional
            Distance to the foreground: the kernel also sums the silhouette's
            body side (every ``stride``-th point's distance, capped at ``cap``)
            in the same pass over the points.
        scale : ndarray, shape (n,), optional
            The poses' scales (:meth:`pose`), for the facing test.
        at : int
            Column of ``now`` of the first pose.

        Returns
        -------
        residual : tuple of ndarray, shape (L, n) each
            Mean squared difference with ``prev`` over the points visible in
            both (float64), and their number.
        body : ndarray, shape (n,)
            The silhouette's body side, 0 without ``distance``.
        """
        L, S, n = self.n_limbs, self.n_points, pose.n_poses
        pl = self.placer
        none3 = (np.zeros((L, S, 0), np.float32), np.zeros((L, S, 0), bool))
        sq_sum, counts = np.empty((L, n)), np.empty((L, n), np.int64)
        body = np.empty(n)
        surface_samples(pose.linear, pose.origin, pl.slots, self._lp, self._ln, self.limb_points, pl.KR, pl.Kt[:, 0],
                        pl.centre[:, 0],
                        image, *now, int(at), *(prev if prev is not None else none3),
                        np.arange(n) if cols is None else cols, sq_sum, counts,
                        np.zeros((0, 0), np.float32) if distance is None else distance, np.float32(cap),
                        int(stride), body,
                        np.zeros(0, np.float32) if scale is None else (1.0 / np.square(scale)).astype(np.float32))
        mse = sq_sum / np.maximum(counts, 1)
        return (mse, counts), body


def check_frames(frames, camera, source=""):
    """TrackingError unless the frames (F, H, W) are at the camera's resolution."""
    h, w = frames.shape[1:3]
    if (w, h) != tuple(camera.resolution):
        raise TrackingError(f"{source}: frames are {w}x{h}, the camera's resolution is "
                            f"{camera.resolution[0]}x{camera.resolution[1]}")
