"""The sequential Monte Carlo engine (paper eq. 3): propagate by the prior, weigh by the terms, resample.

:class:`Tracker` holds one clip's run and its whole state (particles,
log-weights, the previous frame's surface samples, the estimates so far).
:meth:`Tracker.step` processes the next frame and returns its
:class:`Progress`; :meth:`Tracker.result` is the result of the frames done
so far at any time; :meth:`Tracker.run` steps to the end. The Blender
operator steps it from a modal timer, the command line and the Python API
run it.

Per frame t >= 1 every particle takes one step of the dynamics
(:mod:`.state`), is posed (:class:`~.geometry.BodyGeometry`), and its
log-weight gains ``temper * (sum of the tempered terms) + (sum of the
others)`` (:mod:`.terms`). The estimate is the weighted posterior mean
(circular for the phase); with the weights' effective sample size below
``resample_threshold * N`` the particles are resampled systematically and the
weights reset. Frame 0 is the initial cloud, unweighted.

The dynamics are :class:`~.state.ModelDynamics` (the eigen-walk prior; with
``gait`` the root moves by the planted foot) or, for the no-model baseline,
:class:`~.state.AngleDynamics`.
"""

import functools
import json
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, fields, replace
from typing import NamedTuple

import numpy as np
from threadpoolctl import ThreadpoolController

from ..core.errors import TrackingError
from ..core.joints import JOINT_NAMES
from ..core.rotations import matrix_to_euler
from .foreground import ForegroundModel, focus_box
from .geometry import BodyGeometry, check_frames
from .kernels import flight_update, joint_spread_terms, lowest_samples, place_small, planted_step, pose_chain, sincos
from .options import TrackerOptions
from ..core.foot_contact import FootContact
from .pose_batch import ModelAngles
from .result import TrackingResult
from .state import AngleDynamics, ModelDynamics
from .terms import Measurements, build_terms
from .terms.ground import contact_height


#: From this many particles on, the dynamics run in two fixed halves (:meth:`Tracker._propagate`).
DYNAMICS_HALVES = 2048


@functools.lru_cache(maxsize=1)
def blas_controller():
    """The process's :class:`threadpoolctl.ThreadpoolController` (inspecting the loaded libraries once)."""
    return ThreadpoolController()


class Weighing(NamedTuple):
    """The terms' verdict on N particles at one frame (:meth:`Tracker.weigh`).

    Parameters
    ----------
    tempered : ndarray, shape (N,)
        Sum of the tempered terms (image evidence), before ``temper``.
    untempered : ndarray, shape (N,)
        Sum of the others (geometry).
    occluded : ndarray of bool, shape (L, N)
    joints : ndarray, shape (15, 3, N)
        World evaluation joints of every particle.
    samples : tuple of ndarray, shape (L, S, N), or None
        The frame's surface samples and their visibility.
    """

    tempered: np.ndarray
    untempered: np.ndarray
    occluded: np.ndarray
    joints: np.ndarray
    samples: tuple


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


def joint_spread(J, mean):
    """``((J - mean[..., None]) ** 2).sum(axis=1).mean(axis=0)`` (N,) of joints J (15, 3, N) float32, compiled.

    :func:`~.kernels.joint_spread_terms` (the same numbers; numpy's
    float64 temporaries of (15, 3, N) took ~0.9 ms at N = 10^4, on the step's
    serial path). Other dtypes take the numpy expression.
    """
    if J.dtype != np.float32 or J.ndim != 3:
        return ((J - mean[..., None]) ** 2).sum(axis=1).mean(axis=0)
    out = np.empty(J.shape[-1])
    joint_spread_terms(np.ascontiguousarray(J), np.ascontiguousarray(mean, dtype=np.float64), out)
    return out


def build_dynamics(problem, options, geometry, model_angles):
    """The prior of ``options``: :class:`ModelDynamics` (foot contact with ``gait``) or, for no-model, :class:`AngleDynamics`."""
    model = problem.model
    if options.baseline == "no-model":
        idx = [model.channels_.index(c) for c in geometry.channels]
        return AngleDynamics(model, model_angles, idx, problem.fps, options.noise)
    contact = None
    if options.gait:
        contact = FootContact(geometry.body, geometry.channels, problem.rotation_order, compiled=pose_chain,
                              place=place_small, trig=sincos, lowest=lowest_samples, planted=planted_step)
    # the floor's world Z is the file's Y (BVH: Y up): the flight phase lands the lowest foot where the
    # ground term expects it, at the floor plus the clearance
    return ModelDynamics(model, model_angles, options.noise, contact=contact, scale=options.scale,
                         floor=contact_height(problem, options), fps=problem.fps, flight=flight_update)


def _halves(n):
    """The two fixed halves of ``range(n)`` (the dynamics' and the resampling's split)."""
    return slice(0, n // 2), slice(n // 2, n)


def _empty_like(particles, n):
    """Empty arrays for n particles shaped as the set fields of ``particles``: {field name: array}."""
    out = {}
    for f in fields(particles):
        v = getattr(particles, f.name)
        if v is not None:
            out[f.name] = np.empty((n,) + v.shape[1:], v.dtype)
    return out


class Tracker:
    """Track one clip, a frame per :meth:`step`.

    Parameters
    ----------
    problem : Problem
    options : TrackerOptions
    skip : sequence of str
        Terms to leave out although ``options`` turns them on (the walker
        search scores its hypotheses without the appearance term, which is
        calibrated from a start it does not have yet).

    Attributes
    ----------
    geometry : BodyGeometry
    dynamics : ModelDynamics or AngleDynamics
    terms : tuple of Term
        The observation terms in use, in summation order.
    frame : int
        The next frame :meth:`step` processes (0 before the first).
    particles : Particles or None
        The current cloud (after the last step's resampling, if any).
    log_weights : ndarray, shape (N,), or None
    """

    def __init__(self, problem, options=TrackerOptions(), skip=()):
        options.check()
        check_frames(problem.frames, problem.camera, problem.source)
        self.problem, self.options = problem, options
        self.geometry = BodyGeometry(problem.skeleton, problem.model.channels_, problem.camera,
                                     problem.rotation_order, options.n_points)
        self.channels = self.geometry.channels
        self.model_angles = ModelAngles(problem.model, self.channels)
        self.dynamics = build_dynamics(problem, options, self.geometry, self.model_angles)
        # Each limb's surface samples follow its image width at the last estimate (BodyGeometry.fit_points),
        # from the start's pose on; without a start (the walker search's scoring) every limb keeps n_points.
        self._fit_points = problem.start is not None
        if self._fit_points:
            angles, root, rotation, scale = self.dynamics.first_poses(problem.start)[0]
            self.geometry.fit_points(self.geometry.axes(self.geometry.pose(angles, root, rotation, scale))[..., 0],
                                     problem.start.scale)
        self.terms = tuple(term for term in build_terms(problem, options, self.geometry) if term.name not in skip)
        # The terms' one foreground (terms/__init__._Shared), focused on the walker after each frame.
        # A re-find's window onto another tracker's foreground (refind.py) is left as that tracker focuses it.
        self._foreground = next((t.foreground for t in self.terms if getattr(t, "foreground", None) is not None),
                                None) if options.focus else None
        if not isinstance(self._foreground, ForegroundModel):
            self._foreground = None
        # The terms' own foreground (not a re-find's window onto another's), whose next frame's
        # box-free work is made while a step finishes (step).
        self._ahead_of = next((t.foreground for t in self.terms
                               if isinstance(getattr(t, "foreground", None), ForegroundModel)), None)
        self._ahead = None          # (t, future of the foreground's prefetch(t))
        self._surface_terms = any(term.needs_surface for term in self.terms)
        self._silhouette = self.term("silhouette")
        self.frame = 0
        self.particles = self.log_weights = None
        self._rng = np.random.default_rng(options.seed)
        # Each frame's samples of I_t at every particle's pose (and their visibility),
        # read back at t + 1 as I_{t-1}: two buffers, used in turn.
        self._buffers = None
        self._prev = self._parents = None
        self._seconds = []
        self._records = {k: [] for k in ("angles", "root", "rotation", "joints", "phase", "speed", "spread", "ess",
                                         "occluded", "limb_axes", "scale", "scale_spread", "log_evidence")}
        self._pool = None
        self._frame_job = None      # (t, future of _frame_input(t)) made while the dynamics run
        #: (frame, heading in degrees) of each re-seed by the walker search (:func:`.refind.follow`).
        self.refinds = []

    # ------------------------------------------------------------------ public
    @property
    def n_frames(self):
        return len(self.problem.frames)

    @property
    def last_evidence(self):
        """The last frame's log-evidence log p(I_t | I_<t) (0 at frame 0)."""
        return self._records["log_evidence"][-1]

    @property
    def done(self):
        """Every frame has been processed."""
        return self.frame >= self.n_frames

    @property
    def term_names(self):
        return tuple(term.name for term in self.terms)

    def term(self, name):
        """The term in use called ``name``, or None."""
        return next((term for term in self.terms if term.name == name), None)

    def step(self):
        """Process the next frame; its :class:`Progress`.

        Raises
        ------
        TrackingError
            After the last frame.
        """
        if self.done:
            raise TrackingError(f"{self.problem.source}: all {self.n_frames} frames are tracked")
        opt = self.options
        N, t = opt.particles, self.frame
        if t == 0 and self.particles is None:
            self.begin()
        tic = time.perf_counter()
        if t > 0:
            # The frame's decoding and foreground do not depend on the particles: with a second
            # thread they are made while this one runs the dynamics.
            self._frame_job = (t, self._pool_executor().submit(self._frame_input, t)) if opt.threads > 1 else None
            self.particles = self._propagate(self.particles)
        now = self._buffers[t % 2] if self._buffers is not None else None
        ll, lg, occluded, J, _ = self.weigh(self.particles, now)
        if opt.threads > 1 and self._ahead_of is not None and t + 1 < self.n_frames:
            # The next frame's decoding and pixel tests do not depend on this frame's estimate (its focus
            # box does): a weighing thread makes them while this one finishes the frame.
            self._ahead = (t + 1, self._pool_executor().submit(self._ahead_of.prefetch, t + 1))
        evidence = 0.0
        if t > 0:
            gain = opt.temper * ll + lg
            # log p(I_t | I_<t) as the filter estimates it: the gain's mean under the previous weights.
            prior = self.log_weights - self.log_weights.max()
            prior -= np.log(np.exp(prior).sum())
            top = float((prior + gain).max())
            evidence = top + float(np.log(np.exp(prior + gain - top).sum()))
            self.log_weights = self.log_weights + gain
        w = np.exp(self.log_weights - self.log_weights.max())
        w /= w.sum()
        ess = 1.0 / (w @ w) / N
        est = self.dynamics.estimate(self.particles, w)
        mean_j = J @ w
        spread = float(np.sqrt(w @ joint_spread(J, mean_j)))
        occ = occluded.astype(np.float64) @ w
        self._parents = None
        if ess < opt.resample_threshold:
            # The samples stay where they are: the next frame reads each particle's at its parent's column.
            self._parents = systematic_resample(w, self._rng)
            # Without the angles' cache: the next step's dynamics evaluate the new angles anyway.
            self.particles = self._resampled(replace(self.particles, tracked=None), self._parents)
            self.log_weights = np.zeros(N)
        self._prev = now
        if t > 0:
            self._seconds.append(time.perf_counter() - tic)
        self._record(est, spread, ess, occ)
        self._records["log_evidence"].append(evidence)
        if t == 0 and not self.done:
            self._warm_up()
        self.frame += 1
        if self.done:
            self.close()
        return Progress(t, self.n_frames, float(ess), self._seconds[-1] if self._seconds else 0.0)

    def run(self):
        """Step to the clip's end: a generator of :class:`Progress` (stopping early leaves a partial result)."""
        try:
            while not self.done:
                yield self.step()
        finally:
            self.close()

    def result(self):
        """The :class:`~.result.TrackingResult` of the frames done so far (``partial`` until the last).

        Raises
        ------
        TrackingError
            Before the first frame.
        """
        out = self._records
        if not out["angles"]:
            raise TrackingError(f"{self.problem.source}: no frame has been tracked yet")
        no_model = self.options.baseline == "no-model"
        geo = self.geometry
        appearance = self.term("appearance")
        arrays = {
            "angles": np.array(out["angles"]),
            "channels": np.array(self.channels if no_model else self.problem.model.channels_, dtype=str),
            "tracked_channels": np.array(self.channels, dtype=str),
            "root_position": np.array(out["root"]),
            "root_rotation": matrix_to_euler(np.array(out["rotation"]), self.problem.rotation_order),
            "joints": np.array(out["joints"]),
            "joint_names": np.array(JOINT_NAMES, dtype=str),
            "phase": np.array(out["phase"]),
            "speed": np.array(out["speed"]),
            "spread": np.array(out["spread"]),
            "ess": np.array(out["ess"]),
            "occluded": np.array(out["occluded"]),
            "limb_names": np.array(geo.names, dtype=str),
            "limb_axes": np.array(out["limb_axes"], dtype=np.float64),
            "limb_radii": geo.radii.copy(),
            "scale": np.array(out["scale"]),
            "scale_spread": np.array(out["scale_spread"]),
            "log_evidence": np.array(out["log_evidence"]),
            "refind_frames": np.array([f for f, _ in self.refinds], dtype=np.int64),
            "refind_headings": np.array([h for _, h in self.refinds], dtype=np.float64),
            "seconds_per_frame": float(np.mean(self._seconds)) if self._seconds else 0.0,
            "particles": np.int64(self.options.particles),
            "seed": np.int64(self.options.seed),
            "sigma0": float(appearance.sigma0) if appearance is not None else float("nan"),
            "baseline": np.array(self.options.baseline or ""),
            "terms": np.array(self.term_names, dtype=str),
            "options": np.array(json.dumps(self.options.as_dict(), sort_keys=True)),
            "partial": np.bool_(not self.done),
        }
        return TrackingResult(arrays)

    def close(self):
        """Shut the weighing threads down (a later :meth:`step` starts them again)."""
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None
        self._frame_job = self._ahead = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def begin(self, particles=None):
        """Before frame 0: the terms' calibration, then the initial cloud (:meth:`step` calls it).

        Parameters
        ----------
        particles : Particles, optional
            The initial cloud (N of them); by default the dynamics' draw around
            the problem's start.
        """
        if self.frame != 0:
            raise TrackingError("begin comes before the first frame")
        for term in self.terms:
            term.start(self)
        N = self.options.particles
        if particles is None:
            particles = self.dynamics.init(self.problem.start, N, self._rng)
        elif len(particles.root) != N:
            raise TrackingError(f"begin was given {len(particles.root)} particles, the options say {N}")
        else:
            particles = self.dynamics.adopt(particles)
        self.particles = particles
        self.log_weights = np.zeros(N)
        if self._surface_terms:
            L, S = self.geometry.n_limbs, self.geometry.n_points
            self._buffers = [(np.empty((L, S, N), np.float32), np.empty((L, S, N), bool)) for _ in range(2)]

    def _pool_executor(self):
        """The weighing threads (started on first use, shut down by :meth:`close`)."""
        if self._pool is None:
            self._pool = ThreadPoolExecutor(self.options.threads)
        return self._pool

    def _propagate(self, particles):
        """One step of the dynamics; from :data:`DYNAMICS_HALVES` particles on in two fixed halves.

        Every particle's step depends on that particle and its draws alone, so
        the halves run in parallel (the second on a weighing thread), each with
        its own random stream drawn from the tracker's: the result depends on
        N, not on the threads or blocks. Below the split, one call on the
        tracker's stream.
        """
        n = len(particles.root)
        if n < DYNAMICS_HALVES:
            return self.dynamics.propagate(particles, self._rng)
        halves = _halves(n)
        streams = [np.random.default_rng(s) for s in self._rng.integers(0, 2**63, size=2)]
        parts = self._in_halves(lambda k: self.dynamics.propagate(particles.take(halves[k]), streams[k]))
        out = _empty_like(parts[0], n)
        self._in_halves(lambda k: [np.copyto(v[halves[k]], getattr(parts[k], name)) for name, v in out.items()])
        return replace(parts[0], **out)

    def _resampled(self, particles, index):
        """``particles.take(index)``; from :data:`DYNAMICS_HALVES` particles on, each half of the copy on a thread."""
        n = len(index)
        if n < DYNAMICS_HALVES:
            return particles.take(index)
        halves = _halves(n)
        out = _empty_like(particles, n)
        self._in_halves(lambda k: [np.take(getattr(particles, name), index[halves[k]], axis=0, out=v[halves[k]],
                                           mode="clip") for name, v in out.items()])
        return replace(particles, **out)

    def _in_halves(self, fn):
        """``[fn(0), fn(1)]``, ``fn(1)`` on a weighing thread with more than one thread (BLAS on one thread each)."""
        if self.options.threads <= 1:
            return [fn(0), fn(1)]
        with blas_controller().limit(limits=1, user_api="blas"):
            second = self._pool_executor().submit(fn, 1)
            return [fn(0), second.result()]

    def reseed(self, particles):
        """Replace the cloud after a step (the walker found again, :mod:`.refind`): weights even, no previous samples.

        The next frame's appearance term then has no previous samples to
        compare with (every limb counts as occluded, the same for all particles).
        """
        if self.particles is None:
            raise TrackingError("reseed comes after the first frame")
        if len(particles.root) != self.options.particles:
            raise TrackingError(f"reseed was given {len(particles.root)} particles, the options say "
                                f"{self.options.particles}")
        self.particles = self.dynamics.adopt(particles)
        self.log_weights = np.zeros(self.options.particles)
        self._prev = self._parents = None

    def _map_blocks(self, fn, n):
        """``fn(sl)`` for slices of ``options.block`` covering ``range(n)``, their results in order.

        Blocks keep the per-point arrays (L x S x block) in cache: the work
        per particle is the same, and it runs several times faster than on
        all N at once. With more than one thread the blocks run on a pool
        (the kernels release the GIL); a block writes only its own slices of
        shared outputs, so the result does not depend on the order.
        """
        blocks = [slice(a, min(a + self.options.block, n)) for a in range(0, n, self.options.block)]
        if self.options.threads <= 1:
            return [fn(sl) for sl in blocks]
        self._pool_executor()
        # BLAS's own threads would compete with the pool's for the same cores
        # (measured at N = 10^4 on 2 cores: 0.17-0.18 s per frame with both, 0.11-0.12 with
        # BLAS on one thread per block, 0.14 on one thread alone).
        with blas_controller().limit(limits=1, user_api="blas"):
            futures = [self._pool.submit(fn, sl) for sl in blocks]
            return [f.result() for f in futures]  # re-raises a block's exception here

    def weigh(self, particles, samples=None):
        """The terms' log-densities of ``particles`` at the next frame (:attr:`frame`), block by block.

        Against the previous frame's samples (and its resampling's parents)
        as :meth:`step` would weigh them; the tracker's state is not changed.

        Parameters
        ----------
        particles : Particles
            N of them (e.g. the current cloud, propagated).
        samples : tuple of ndarray, shape (L, S, N), optional
            Filled with the samples of the frame and their visibility; new
            arrays by default (with a term that reads the surface).

        Returns
        -------
        Weighing
        """
        if self.frame == 0 and self.particles is None:
            raise TrackingError("weigh needs the first frame stepped (the terms are calibrated there)")
        N = self.options.particles
        job, self._frame_job = self._frame_job, None
        image = job[1].result() if job is not None and job[0] == self.frame else self._frame_input(self.frame)
        out = self._outputs(N, image, samples)
        self._map_blocks(functools.partial(self._weigh_block, t=self.frame, particles=particles, out=out), N)
        return Weighing(out["ll"], out["lg"], out["occluded"], out["joints"], out["now"])

    def _outputs(self, n, image, samples=None):
        """The arrays :meth:`_weigh_block` writes for ``n`` particles and the frame's ``image``.

        ``samples`` (L, S, n) each, for the frame's surface samples: new arrays by default (with a term
        that reads the surface).
        """
        L, S = self.geometry.n_limbs, self.geometry.n_points
        if samples is None and self._surface_terms:
            samples = (np.empty((L, S, n), np.float32), np.empty((L, S, n), bool))
        return {"ll": np.zeros(n), "lg": np.zeros(n), "occluded": np.zeros((L, n), dtype=bool),
                "joints": np.empty((15, 3, n), dtype=np.float32), "now": samples, "image": image}

    def _frame_input(self, t):
        """Frame ``t`` and the terms' per-frame reading of it (:meth:`Term.begin_frame`), in one thread.

        What the blocks share is read here once (frames decode in order, foregrounds once).
        """
        ahead, self._ahead = self._ahead, None
        if ahead is not None and ahead[0] == t:
            ahead[1].result()       # the prefetch of this frame (re-raises its exception here)
        image = self.problem.frames[t]
        for term in self.terms:
            term.begin_frame(t)
        return image

    @property
    def previous_samples(self):
        """The last frame's surface samples and visibility, (L, S, N) each, and the parents' columns (N,) or None."""
        return self._prev, self._parents

    def _warm_up(self):
        """Load frame 1's compiled kernels now, so that the first timed frame does not pay for it.

        Frame 0 poses and samples the cloud but moves and weighs nothing: the
        dynamics' and the terms' kernels are first called at frame 1, where
        loading them from numba's cache took ~45 ms (a frame at 10^4 takes
        ~40). Two particles of the cloud take one step of the dynamics on a
        throwaway random stream and are weighed on frame 0 against its own
        samples, into throwaway arrays: nothing of the tracker's state changes,
        so neither do its results. The time counts as start-up.
        """
        few = self.particles.take(np.arange(min(2, self.options.particles)))
        few = self.dynamics.propagate(few, np.random.default_rng(0))
        n = len(few.root)
        self._weigh_block(slice(0, n), self.frame, few, self._outputs(n, self.problem.frames[self.frame]), warm=True)

    def _weigh_block(self, sl, t, particles, out, warm=False):
        """:meth:`_weigh` for the particles ``sl``, written into the arrays of ``out`` at ``sl``.

        ``warm``: weigh at frame ``t`` as if it followed itself (the terms
        evaluated and the previous samples read even at frame 0, columns ``sl``), for :meth:`_warm_up`.
        """
        geo = self.geometry
        part = particles.take(sl)
        pose = geo.pose(self.dynamics.angles(part), part.root, part.rotation, part.scale)
        out["joints"][..., sl] = geo.joints(pose)
        m = Measurements(t, pose, geo, part.scale, part.airborne)
        if self._surface_terms:
            m.now = (out["now"][0][..., sl], out["now"][1][..., sl])
            # Resampling leaves the previous samples in place: the kernel reads each particle's parent's column.
            cols = np.arange(sl.start, sl.stop) if self._parents is None or warm else self._parents[sl]
            sil = self._silhouette
            m.residual, m.body = geo.surface(out["image"], pose, out["now"], self._prev if t > 0 or warm else None, cols,
                                             distance=sil.distance(t) if sil is not None else None,
                                             cap=sil.cap if sil is not None else 0.0,
                                             stride=sil.stride if sil is not None else 1, scale=part.scale,
                                             at=sl.start)
        if t == 0 and not warm:
            return
        for term in self.terms:
            out["ll" if term.tempered else "lg"][sl] += term(m)
        if m.occluded is not None:
            out["occluded"][:, sl] = m.occluded

    def _record(self, est, spread, ess, occ):
        """Keep frame's estimate (its pose, joints and limb axes)."""
        out, model, geo = self._records, self.problem.model, self.geometry
        if "coeffs" in est:
            angles = model.evaluate(np.array([est["phase"]]), est["coeffs"])[0]
            tracked = self.model_angles(np.array([est["phase"]]), est["coeffs"][None])
            out["phase"].append(est["phase"])
            out["speed"].append(est["speed"])
        else:
            angles = est["angles"]
            tracked = est["angles"][None]
            out["phase"].append(np.nan)
            out["speed"].append(np.nan)
        scale = est.get("scale", 1.0)
        pose = geo.pose(tracked, est["root"][None], est["rotation"][None], np.array([scale]) if scale != 1.0 else None)
        out["scale"].append(scale)
        out["scale_spread"].append(est.get("scale_spread", 0.0))
        out["joints"].append(geo.joints(pose)[..., 0].astype(np.float64))
        out["limb_axes"].append(geo.axes(pose)[..., 0])
        if self._fit_points:
            geo.fit_points(out["limb_axes"][-1], scale)
        out["angles"].append(angles)
        out["root"].append(est["root"])
        out["rotation"].append(est["rotation"])
        out["spread"].append(spread)
        out["ess"].append(ess)
        out["occluded"].append(occ)
        if self._foreground is not None:
            pixels, depth = self.problem.camera.project(out["joints"][-1])
            if np.all(depth > 0):
                self._foreground.focus(focus_box(pixels))
