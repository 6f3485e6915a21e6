"""The particle filter (paper eq. 3): propagate by the prior, weight by the likelihood, resample.

:class:`ParticleFilter` holds everything for one clip; :meth:`ParticleFilter.run`
is a generator yielding :class:`Progress` after every frame, so that a Blender
modal operator can drive it (and cancel between frames); iterating it to the
end fills :attr:`ParticleFilter.result`.

Per frame t >= 1: every particle takes one step of the prior
(:mod:`.state`), is posed (:mod:`.pose_batch`), its limbs' surface samples
are read in I_t, and its log-weight gains ``temper * log p(I_t | phi_t)``
(:mod:`.likelihood`) and the optional silhouette term, plus the optional
ground term (:mod:`.scene_terms`). The estimate is the weighted posterior mean (circular
for the phase); with the weights' effective sample size below
``resample_threshold * N`` the particles are resampled systematically and the
weights reset. Frame 0 is the initial cloud, unweighted.
"""

import functools
import os
import time
from concurrent.futures import ThreadPoolExecutor
from contextlib import nullcontext
from dataclasses import dataclass, field, replace

import numpy as np
from threadpoolctl import ThreadpoolController

from ..core.body import BodyModel
from ..core.errors import TrackingError
from ..core.joints import evaluation_joints
from ..core.rotations import matrix_to_euler
from .kernels import rim_extremes, surface_samples
from .likelihood import ImageLikelihood, adjacency, calibrate_sigma, project
from .pose_batch import BodyPoser, FootContact, ModelAngles, SurfacePlacer, place_facing, place_points, tracked_channels
from .scene_terms import GroundTerm, SilhouetteTerm
from .state import AngleDynamics, ModelDynamics, NoiseLevels, Particles


@functools.lru_cache(maxsize=1)
def blas_controller():
    """The process's :class:`threadpoolctl.ThreadpoolController` (inspecting the loaded libraries once)."""
    return ThreadpoolController()


#: Accepted values of ``TrackerOptions.baseline``.
BASELINES = (None, "prior-only", "no-model")


@dataclass(frozen=True)
class TrackerOptions:
    """Settings of one tracking run (defaults are the tracker's).

    Parameters
    ----------
    particles : int
        N.
    seed : int
        Seeds the one :class:`numpy.random.Generator` of the run.
    n_points : int
        Surface samples per limb (n_s).
    ground : bool
        :class:`~cyclic_motion.tracking.scene_terms.GroundTerm`.
    gait : bool
        Translation along the heading by speed x stride (:class:`ModelDynamics`).
    contact : bool
        With ``gait``: the root moves by what keeps the stance foot planted
        (:class:`~cyclic_motion.tracking.pose_batch.FootContact`) rather than by
        the model's stride along a heading.
    gait_scale : bool
        With ``contact``: a gait scale kappa in the state, the factor between the
        planted foot's displacement and the root's (:class:`ModelDynamics`).
    silhouette : bool
        :class:`~cyclic_motion.tracking.scene_terms.SilhouetteTerm`.
    feet_row : bool
        With ``silhouette``: the feet's lowest image row lies on the
        foreground's lower edge, N(0, ``feet_row_px``). With the feet on the
        known floor (``ground``) that row measures the distance along the
        viewing ray, independently of how well the model's legs fit.
        Not tempered: one number per frame, not a product over correlated points.
    head_row : bool
        With ``silhouette``: the head's highest image row (over its rims) lies
        on the foreground's upper edge, N(0, ``head_row_px``), not tempered.
        With the feet row it measures the body's image height, hence its
        distance, without the floor: at 14.5 m a floor 1 mm off moves the
        feet on the floor, seen on the same image row, 13 mm along the ray.
        For upright bodies (walking, running), whose highest point is the head.
    template : bool
        Also compare each limb with its appearance in frame 0 at the initial
        pose (:meth:`ImageLikelihood.log_likelihood`).
    temper : float
        Exponent of the image terms (eq. 5 and the silhouette; 1: the paper's).
        The default 0.1 flattens them against weight collapse: the effective
        sample size after an update is otherwise ~0.1-3 % of N, and the few
        survivors carry the estimate wherever the (biased) image terms pull.
    baseline : {None, "prior-only", "no-model"}
        prior-only: no image term; no-model: random walk on the joint angles.
    sigma_slope : float
        Of sigma(alpha) (:class:`ImageLikelihood`).
    ground_sigma : float
        Metres (default 1 cm: the feet's lowest rim vertex varies by 5-10 mm
        over a walk's frames in the CMU walks, sd; it was 2 cm with the
        lowest surface sample).
    silhouette_px : float
        Pixel scale of the silhouette term at 640 pixels width (scaled with the width).
    feet_row_px, head_row_px : float
        Pixels, at 640 pixels width (scaled with the width).
    resample_threshold : float
        Resample when ESS < this fraction of N.
    block : int
        Particles weighed at once (memory and cache; no effect on the result).
    threads : int
        Threads weighing blocks in parallel (default: up to 2, the cores
        there are; no effect on the result). 1 runs everything in the caller's thread.
    noise : NoiseLevels
    """

    particles: int = 10000
    seed: int = 0
    n_points: int = 30
    ground: bool = True
    gait: bool = True
    contact: bool = True
    gait_scale: bool = False
    silhouette: bool = True
    feet_row: bool = True
    head_row: bool = True
    template: bool = False
    temper: float = 0.1
    baseline: str = None
    sigma_slope: float = 1.0
    ground_sigma: float = 0.01
    silhouette_px: float = 6.0
    feet_row_px: float = 2.0
    head_row_px: float = 2.0
    resample_threshold: float = 0.5
    block: int = 1024
    threads: int = field(default_factory=lambda: min(2, os.cpu_count() or 1))
    noise: NoiseLevels = field(default_factory=NoiseLevels)

    def check(self):
        """Raise TrackingError for an unusable setting."""
        if not isinstance(self.particles, (int, np.integer)) or self.particles <= 0:
            raise TrackingError(f"number of particles must be a positive integer, got {self.particles}")
        if self.n_points < 4:
            raise TrackingError(f"need at least 4 surface points per limb, got {self.n_points}")
        if not isinstance(self.block, (int, np.integer)) or self.block <= 0:
            raise TrackingError(f"block must be a positive integer, got {self.block}")
        if not isinstance(self.threads, (int, np.integer)) or self.threads <= 0:
            raise TrackingError(f"threads must be a positive integer, got {self.threads}")
        if self.baseline not in BASELINES:
            raise TrackingError(f"unknown baseline {self.baseline!r}; choose from prior-only, no-model")
        if not (self.temper > 0):
            raise TrackingError(f"temper must be positive, got {self.temper}")


@dataclass(frozen=True)
class Problem:
    """One clip to track.

    Parameters
    ----------
    frames : ndarray, shape (F, H, W), float32
        Greyscale in [0, 1], at the camera's resolution (scaled by ``K``).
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
    source : str
        For messages.
    colour_frames : ndarray, shape (F, H, W, 3), uint8, optional
        For the silhouette's background model.
    """

    frames: np.ndarray
    camera: object
    skeleton: object
    model: object
    start: object
    fps: float
    rotation_order: str = "ZYX"
    floor: float = None
    source: str = ""
    colour_frames: np.ndarray = None


@dataclass(frozen=True)
class Progress:
    """After one frame: ``frame`` index, ``n_frames``, ``ess`` fraction, ``seconds`` of its step."""

    frame: int
    n_frames: int
    ess: float
    seconds: float


def systematic_resample(weights, rng):
    """Indices of a systematic resample (one uniform offset, N evenly spaced pointers).

    Parameters
    ----------
    weights : ndarray, shape (N,)
        Normalised.
    rng : numpy.random.Generator

    Returns
    -------
    ndarray of int, shape (N,)
    """
    n = weights.size
    pointers = (rng.random() + np.arange(n)) / n
    cdf = np.cumsum(weights)
    cdf[-1] = 1.0
    return np.searchsorted(cdf, pointers, side="left")


class ParticleFilter:
    """Track one clip.

    Parameters
    ----------
    problem : Problem
    options : TrackerOptions

    Attributes
    ----------
    result : dict or None
        After :meth:`run` finished: per-frame arrays (see :meth:`run`).
    sigma0 : float
        The calibrated sigma_0 (NaN for prior-only).
    """

    def __init__(self, problem, options=TrackerOptions()):
        options.check()
        self.problem, self.options = problem, options
        model, skel = problem.model, problem.skeleton
        self.body = BodyModel(skel, n_points=options.n_points)
        cam = problem.camera
        h, w = problem.frames.shape[1:]
        if (w, h) != tuple(cam.resolution):
            raise TrackingError(f"{problem.source}: frames are {w}x{h}, the camera's resolution is "
                                f"{cam.resolution[0]}x{cam.resolution[1]}")
        joints = set(self.body.joints.tolist()) | set(evaluation_joints(skel).joints.tolist())
        self.channels = tracked_channels(skel, model.channels_, joints)
        self.poser = BodyPoser(self.body, self.channels, cam, problem.rotation_order)
        self.model_angles = ModelAngles(model, self.channels)
        if options.baseline == "no-model":
            idx = [model.channels_.index(c) for c in self.channels]
            self.dynamics = AngleDynamics(model, self.model_angles, idx, problem.fps, options.noise)
        else:
            contact = FootContact(self.body, self.channels, problem.rotation_order) if options.contact else None
            self.dynamics = ModelDynamics(model, self.model_angles, skel, options.noise, gait=options.gait,
                                          contact=contact, gait_scale=options.gait_scale)
        posed = self.poser.kinematics.joints  # the slots of a PoseBatch
        self.slots = np.array([posed.index(int(j)) for j in self.body.joints])
        self.eval_slots = np.array([posed.index(int(j)) for j in self.poser.eval_joints.joints])
        self.axis_local = np.array([[lb.origin, lb.to_bone(np.array([0.0, 0.0, lb.length]))]
                                    for lb in self.body.limbs])
        self.ground = None
        if options.ground:
            if problem.floor is None or not np.isfinite(problem.floor):
                raise TrackingError(f"{problem.source}: the ground term needs the floor height")
            self.ground = GroundTerm(cam.R, cam.t, problem.floor, options.ground_sigma)
        # The silhouette is an image term: the prior-only baseline must not see it
        # (it did once, and then "prior-only" was a silhouette tracker).
        if options.silhouette and options.baseline != "prior-only":
            colour = problem.frames if problem.colour_frames is None else problem.colour_frames
            self.silhouette = SilhouetteTerm(colour, cam.K, options.silhouette_px * w / 640.0)
        else:
            self.silhouette = None
        r = np.array([lb.radii[:, 0] for lb in self.body.limbs])  # lateral semi-axes (L, 2)
        self.likelihood = ImageLikelihood(cam.K, (w, h), r, adjacency(self.body.names), sigma0=1.0,
                                          sigma_slope=options.sigma_slope)
        self.feet = np.array([i for i, n in enumerate(self.body.names) if n.endswith("foot")])
        self.placer = SurfacePlacer(self.slots, self.body.local_points, self.body.local_normals,
                                    self.poser.R, self.poser.t, cam.K)
        self.feet_row_px = options.feet_row_px * w / 640.0 if options.feet_row and self.silhouette is not None else None
        self.head_row_px = options.head_row_px * w / 640.0 if options.head_row and self.silhouette is not None else None
        # The feet's lowest height and image row and the head's highest row come from their rims,
        # the rendered limbs' extreme points: the lowest surface sample sits 0.6-1.4 px above the
        # foreground's edge. The kernel takes all three extremes over all these rims; for an
        # upright body the lowest point and row are then a foot's and the highest row the head's.
        self.rim_limbs = self.feet
        if self.head_row_px is not None:
            if "head" not in self.body.names:
                raise TrackingError(f"{problem.source}: the head row needs a head in the body model")
            self.rim_limbs = np.append(self.feet, self.body.names.index("head"))
        self.rims = np.stack([self.body.rings(i) for i in self.rim_limbs]).astype(np.float32)
        self.feet_rims = self.rims[:len(self.feet)]
        # Points the silhouette's body side counts: every stride-th of each limb's.
        self.body_count = len(self.body.limbs) * len(range(0, self.body.n_points, self.silhouette.stride)) \
            if self.silhouette is not None else 0
        self.up_K = self.ground.up_direction(cam.K) if self.ground is not None else np.zeros(3, np.float32)
        self.sigma0 = float("nan")
        self.template = None
        self.result = None

    # ----------------------------------------------------------------- geometry
    def place(self, angles, root, rotation):
        """Camera-coordinate geometry of N poses, for analysis and tests (the weighing uses :meth:`_surface`).

        Returns
        -------
        points : ndarray, shape (L, S, 3, N)
        facing : ndarray of bool, shape (L, S, N)
        axes : ndarray, shape (L, 2, 3, N)
        pose : PoseBatch
        """
        pose = self.poser.pose(angles, root, rotation)
        R, t = self.poser.R, self.poser.t
        points, facing = place_facing(pose, self.slots, self.body.local_points, self.body.local_normals, R, t)
        axes = place_points(pose, self.slots, self.axis_local, R, t)
        return points, facing, axes, pose

    def _extremes(self, pose):
        """The body's extremes over the rims of :attr:`rim_limbs` (:func:`~.kernels.rim_extremes`).

        Returns
        -------
        low : ndarray, shape (n,)
            World height of the lowest point (a foot's).
        row, top : ndarray, shape (n,)
            Image rows of the lowest (a foot's) and the highest point (the head's, with the head row).
        """
        pl, n = self.placer, pose.n_poses
        low, row, top = np.empty(n), np.empty(n), np.empty(n)
        rim_extremes(pose.linear, pose.origin, self.slots[self.rim_limbs], self.rims, pl.KR, pl.Kt[:, 0],
                     self.up_K, low, row, top)
        low -= self.ground.offset if self.ground is not None else 0.0
        return low, row, top

    def _surface(self, t, pose, now, prev=None, cols=None):
        """The surface points of ``pose`` in frame ``t``: :func:`~.kernels.surface_samples`.

        Parameters
        ----------
        t : int
        pose : PoseBatch
            n poses.
        now : tuple of ndarray, shape (L, S, n)
            ``(values, visible)`` to fill with the samples of frame ``t``.
        prev : tuple of ndarray, shape (L, S, N_prev), optional
            The previous frame's samples to compare with, at columns ``cols`` (n,).

        Returns
        -------
        residual : tuple of ndarray, shape (L, n) each
            Mean squared difference with ``prev`` over the points visible in
            both (float64), and their number.
        body : ndarray, shape (n,)
            The silhouette's body side (:meth:`SilhouetteTerm.body_cost`), 0 without it.
        """
        L, S, n = len(self.body.limbs), self.body.n_points, pose.n_poses
        pl, sil = self.placer, self.silhouette
        none2, none3 = np.zeros((0, 0), np.float32), (np.zeros((L, S, 0), np.float32), np.zeros((L, S, 0), bool))
        dist = sil.distance(t) if sil is not None else None
        sq_sum, counts = np.empty((L, n)), np.empty((L, n), np.int64)
        body = np.empty(n)
        surface_samples(pose.linear, pose.origin, pl.slots, pl.lp, pl.ln, pl.KR, pl.Kt[:, 0], pl.centre[:, 0],
                        self.problem.frames[t], *now, *(prev if prev is not None else none3),
                        np.arange(n) if cols is None else cols, sq_sum, counts,
                        none2 if dist is None else dist, np.float32(3.0 * sil.sigma_px) if sil else np.float32(0),
                        sil.stride if sil else 1, body)
        mse = sq_sum / np.maximum(counts, 1)
        return (mse, counts), body

    def _joints(self, pose):
        """World evaluation joints (15, 3, N)."""
        return place_points(pose, self.eval_slots, self.poser.eval_joints.local[:, None, :])[:, 0]

    def _calibrate(self):
        """sigma_0 from the initial state's residuals between frames 0 and 1 (no truth)."""
        start = self.problem.start
        dyn = self.dynamics
        if isinstance(dyn, ModelDynamics):
            one = Particles(root=start.root[None], rotation=start.rotation[None], coeffs=start.coeffs[None],
                            phase=np.array([start.phase]), speed=np.array([start.speed]))  # frame 0
            nxt = replace(one, phase=np.array([start.phase + start.speed]))     # frame 1, root still frame 0's
            if dyn.contact is not None:
                step = dyn.planted(one, nxt)
            elif dyn.gait:
                step = start.speed * dyn.stride * dyn.heading(start.rotation[None])
            else:
                step = 0.0
            nxt = replace(nxt, root=nxt.root + step)
            a0, a1 = dyn.angles(one), dyn.angles(nxt)
            roots = (one.root, nxt.root)
        else:
            a0 = self.model_angles(np.array([start.phase]), start.coeffs[None])
            a1 = self.model_angles(np.array([start.phase + start.speed]), start.coeffs[None])
            roots = (start.root[None], start.root[None])
        L, S = len(self.body.limbs), self.body.n_points
        vals = []
        for k, (a, r) in enumerate(((a0, roots[0]), (a1, roots[1]))):
            now = np.empty((L, S, 1), np.float32), np.empty((L, S, 1), bool)
            self._surface(min(k, len(self.problem.frames) - 1), self.poser.pose(a, r, start.rotation[None]), now)
            vals.append(now)
        self.template = (vals[0][0], vals[0][1])
        return calibrate_sigma(vals[1][0], vals[1][1], vals[0][0], vals[0][1])

    # ---------------------------------------------------------------- the loop
    def run(self):
        """Track every frame; a generator of :class:`Progress`.

        On completion :attr:`result` holds, F = number of frames:
        ``angles`` (F, m) in ``channels`` (the model's channels; the tracked
        ones for no-model), ``root_position`` (F, 3) file axes,
        ``root_rotation`` (F, 3) Euler in the problem's order, ``joints``
        (F, 15, 3) world, ``phase`` (F,) (NaN for no-model), ``speed`` (F,),
        ``gait_scale`` (F,) (NaN without it), ``spread`` (F,) weighted RMS distance (m) of the particles' 15 joints
        from their mean, ``ess`` (F,) fraction before resampling,
        ``occluded`` (F, L) weighted fraction of particles counting each limb
        occluded, ``limb_axes`` (F, L, 2, 3) of the estimate in camera
        coordinates, ``limb_radii`` (L, 2), ``seconds_per_frame`` (mean of the
        filter steps).
        """
        opt, prob = self.options, self.problem
        rng = np.random.default_rng(opt.seed)
        use_image = opt.baseline != "prior-only"
        if use_image:
            self.sigma0 = self._calibrate()
            self.likelihood = ImageLikelihood(prob.camera.K, self.likelihood.size, self.likelihood.radii,
                                              self.likelihood.adjacent, self.sigma0, opt.sigma_slope)
        N, F = opt.particles, len(prob.frames)
        L, S = len(self.body.limbs), self.body.n_points
        out = {k: [] for k in ("angles", "root", "rotation", "joints", "phase", "speed", "gait_scale", "spread",
                               "ess", "occluded", "limb_axes")}
        particles = self.dynamics.init(prob.start, N, rng)
        logw = np.zeros(N)
        # Each frame's samples of I_t at every particle's pose (and their
        # visibility), read back at t + 1 as I_{t-1}: two buffers, used in turn.
        buffers = [(np.empty((L, S, N), np.float32), np.empty((L, S, N), bool)) for _ in range(2)] \
            if use_image else [None, None]
        prev, parents = None, None
        seconds = []
        # Shut down with the generator, also when a caller stops iterating early.
        with ThreadPoolExecutor(opt.threads) if opt.threads > 1 else nullcontext() as pool:
            blocks = functools.partial(self._map_blocks, pool=pool)
            for t in range(F):
                tic = time.perf_counter()
                if t > 0:
                    particles = self.dynamics.propagate(particles, rng)
                now = buffers[t % 2]
                ll, lg, occluded, J = self._weigh(t, particles, prev, parents, now, use_image, blocks)
                if t > 0:
                    logw = logw + opt.temper * ll + lg
                w = np.exp(logw - logw.max())
                w /= w.sum()
                ess = 1.0 / (w @ w) / N
                est = self.dynamics.estimate(particles, w)
                mean_j = J @ w
                spread = float(np.sqrt(w @ ((J - mean_j[..., None]) ** 2).sum(axis=1).mean(axis=0)))
                occ = occluded.astype(np.float64) @ w
                parents = None
                if ess < opt.resample_threshold:
                    # The samples stay where they are: the next frame reads each
                    # particle's at its parent's column.
                    parents = systematic_resample(w, rng)
                    particles = particles.take(parents)
                    logw = np.zeros(N)
                prev = now
                if t > 0:
                    seconds.append(time.perf_counter() - tic)
                self._store(out, est, spread, ess, occ)
                yield Progress(t, F, float(ess), seconds[-1] if seconds else 0.0)
        self.result = self._finish(out, seconds)

    def _map_blocks(self, fn, n, pool=None):
        """``fn(sl)`` for slices of ``options.block`` covering ``range(n)``, their results in order.

        Blocks keep the per-point arrays (L x S x block) in cache: the work
        per particle is the same, and it runs several times faster than on
        all N at once. With a ``pool`` the blocks run on its threads (numpy
        and OpenCV release the GIL in their loops); a block writes only its
        own slices of shared outputs, so the result does not depend on the
        order.
        """
        blocks = [slice(a, min(a + self.options.block, n)) for a in range(0, n, self.options.block)]
        if pool is None:
            return [fn(sl) for sl in blocks]
        # BLAS's own threads would compete with the pool's for the same cores
        # (measured at N = 10^4 on 2 cores: 0.17-0.18 s per frame with both, 0.11-0.12 with
        # BLAS on one thread per block, 0.14 on one thread alone).
        with blas_controller().limit(limits=1, user_api="blas"):
            futures = [pool.submit(fn, sl) for sl in blocks]
            return [f.result() for f in futures]  # re-raises a block's exception here

    def _weigh(self, t, particles, prev, parents, now, use_image, map_blocks):
        """Log-likelihood of every particle at frame ``t``, block by block (:meth:`_map_blocks`).

        Parameters
        ----------
        t : int
        particles : Particles
        prev : tuple of ndarray, shape (L, S, N), or None
            Samples of I_{t-1} and their visibility, at the poses of frame t - 1.
        parents : ndarray of int, shape (N,), or None
            Column of ``prev`` of each particle (after a resampling; None: its own).
        now : tuple of ndarray, shape (L, S, N), or None
            Filled with the samples of I_t and their visibility (None without the image term).
        use_image : bool
        map_blocks : callable
            :meth:`_map_blocks` with the filter's pool.

        Returns
        -------
        ll : ndarray, shape (N,)
            Image terms (eq. 5 and the silhouette), to be tempered.
        lg : ndarray, shape (N,)
            The ground term (geometry, not tempered).
        occluded : ndarray of bool, shape (L, N)
        joints : ndarray, shape (15, 3, N)
            World evaluation joints of every particle.
        """
        N, L = self.options.particles, len(self.body.limbs)
        out = {"ll": np.zeros(N), "lg": np.zeros(N), "occluded": np.zeros((L, N), dtype=bool),
               "joints": np.empty((15, 3, N), dtype=np.float32), "now": now}
        map_blocks(functools.partial(self._weigh_block, t=t, particles=particles, prev=prev, parents=parents,
                                     use_image=use_image, out=out), N)
        return out["ll"], out["lg"], out["occluded"], out["joints"]

    def _weigh_block(self, sl, t, particles, prev, parents, use_image, out):
        """:meth:`_weigh` for the particles ``sl``, written into the arrays of ``out`` at ``sl``."""
        opt = self.options
        lik = self.likelihood
        part = particles.take(sl)
        pose = self.poser.pose(self.dynamics.angles(part), part.root, part.rotation)
        out["joints"][..., sl] = self._joints(pose)
        now = (out["now"][0][..., sl], out["now"][1][..., sl]) if use_image else None
        # Resampling leaves the previous samples in place: the kernel reads each particle's parent's column.
        cols = np.arange(sl.start, sl.stop) if parents is None else parents[sl]
        if t > 0 and (self.ground is not None or self.feet_row_px is not None or self.head_row_px is not None):
            low, row, top = self._extremes(pose)
            if self.ground is not None:
                out["lg"][sl] += self.ground.log_density(low)
            if self.feet_row_px is not None:
                out["lg"][sl] += self.silhouette.feet_row(t, row, self.feet_row_px)
            if self.head_row_px is not None:
                out["lg"][sl] += self.silhouette.head_row(t, top, self.head_row_px)
        if not use_image:
            return
        residual, body = self._surface(t, pose, now, prev if t > 0 else None, cols)
        if t == 0:
            return
        axes = place_points(pose, self.slots, self.axis_local, self.poser.R, self.poser.t)
        axes_uvz = project(lik.K, axes)
        li, out["occluded"][:, sl] = lik.log_likelihood(
            now[0], now[1], None, None, axes, self.template if opt.template else None, axes_uvz, residual)
        ll = out["ll"]
        ll[sl] += li
        if self.silhouette is not None:
            ll[sl] += self.silhouette.combine(t, body, self.body_count, axes, lik.radii, axes_uvz)

    # ---------------------------------------------------------------- estimates
    def _store(self, out, est, spread, ess, occ):
        model = self.problem.model
        if "coeffs" in est:
            angles = model.evaluate(np.array([est["phase"]]), est["coeffs"])[0]
            tracked = self.model_angles(np.array([est["phase"]]), est["coeffs"][None])
            out["phase"].append(est["phase"])
            out["speed"].append(est["speed"])
            out["gait_scale"].append(est["gait_scale"])
        else:
            angles = est["angles"]
            tracked = est["angles"][None]
            out["phase"].append(np.nan)
            out["speed"].append(np.nan)
            out["gait_scale"].append(np.nan)
        pose = self.poser.pose(tracked, est["root"][None], est["rotation"][None])
        out["joints"].append(self._joints(pose)[..., 0].astype(np.float64))
        out["limb_axes"].append(place_points(pose, self.slots, self.axis_local, self.poser.R, self.poser.t)[..., 0])
        out["angles"].append(angles)
        out["root"].append(est["root"])
        out["rotation"].append(est["rotation"])
        out["spread"].append(spread)
        out["ess"].append(ess)
        out["occluded"].append(occ)

    def _finish(self, out, seconds):
        no_model = self.options.baseline == "no-model"
        return {
            "angles": np.array(out["angles"]),
            "channels": np.array(self.channels if no_model else self.problem.model.channels_, dtype=str),
            "tracked_channels": np.array(self.channels, dtype=str),
            "root_position": np.array(out["root"]),
            "root_rotation": matrix_to_euler(np.array(out["rotation"]), self.problem.rotation_order),
            "joints": np.array(out["joints"]),
            "phase": np.array(out["phase"]),
            "speed": np.array(out["speed"]),
            "gait_scale": np.array(out["gait_scale"]),
            "spread": np.array(out["spread"]),
            "ess": np.array(out["ess"]),
            "occluded": np.array(out["occluded"]),
            "limb_names": np.array(self.body.names, dtype=str),
            "limb_axes": np.array(out["limb_axes"], dtype=np.float64),
            "limb_radii": np.array([lb.radii[:, 0] for lb in self.body.limbs]),
            "seconds_per_frame": float(np.mean(seconds)) if seconds else 0.0,
            "particles": np.int64(self.options.particles),
            "seed": np.int64(self.options.seed),
            "sigma0": float(self.sigma0),
        }
