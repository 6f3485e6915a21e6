"""Find the walker without a pose: where on the floor, which way, at which phase and how big.

:func:`find_walker` gives the tracker its start (:class:`~.state.InitialState`)
from the first frames of a clip and the camera and floor alone, in five steps
(docs/TRACKING.md, the automatic start):

1. **The walker's footprint.** The foreground (:class:`~.foreground.ForegroundModel`)
   of frames 0..K-1 must hold a walker (enough pixels, tall enough); its
   lowest row, highest row and centroid column in frame 0 are the targets.
2. **Hypotheses.** A grid of headings (any of 360 degrees) x phases, the
   model's mean walk (coefficients 0), the model's mean cadence. Each is placed
   by Gauss-Newton on its root's floor position and its size S so that its
   projected feet row, head row and centre column meet the footprint's: the
   feet row on the known floor gives the distance, the image height then the
   size (docs/TRACKING.md, the body's size).
3. **Travel.** The footprints of the first cycle's frames, put on the
   floor, give the walker's way over time (:func:`travel`): walking left or
   right, towards or away, which one silhouette does not tell.
4. **Scores.** Every hypothesis (headings near the travel's, or all without
   one) is carried through 0.6 cycles by the prior's mean motion (the phase
   advances by the cadence, the root by the planted foot) and scored by the
   tracker's own terms through its steps (the appearance term left out: it
   is calibrated from a start). A finer grid follows about the travel's
   heading and the grid's best (or, without a travel, the best, turned round
   and mirrored in the viewing ray), each with the legs swapped or not.
5. **Short filters.** The legs' swap is invisible to the silhouette; the
   limbs' texture tells it over time. Each kept hypothesis starts a small
   particle filter with every term over about one cycle, from a cloud wide in
   heading; the one with the largest accumulated log-evidence
   (``log_evidence``) wins, and its frame-0 state is its initial particles
   weighted by their descendants' final weights (a smoothed start).

The search never reads a truth: :func:`~.problem.load_problem` drops an
init's pose before anything sees it.
"""

import time
from dataclasses import dataclass, replace
from typing import NamedTuple

import cv2
import numpy as np
from scipy.spatial.transform import Rotation

from ..core.errors import TrackingError
from ..core.retarget import BVH_TO_BLENDER
from .engine import Tracker
from .foreground import ForegroundModel, focus_box
from .likelihood import project
from .options import TrackerOptions
from .state import InitialState, Particles, mean_speed

#: A walker's foreground covers at least this fraction of the image and this fraction of its height.
MIN_AREA_FRACTION = 0.002
MIN_HEIGHT_FRACTION = 0.08

#: The size S the placement may reach (people are rarely 30 % off a skeleton's size).
SCALE_RANGE = (0.7, 1.4)


@dataclass(frozen=True)
class SearchOptions:
    """Settings of the walker search.

    Parameters
    ----------
    headings, phases : int
        The coarse grid (headings over 360 degrees, phases over a cycle).
    frames : int
        K: frames 0..K-1 must show the walker.
    score_cycles : float
        The grids are scored over this many cycles of the model's mean cadence
        (a heading's error shows as the walker's drift in depth over time).
    keep : int
        Hypotheses run as short filters (the best headings, each with both phases).
    fine_headings, fine_phases : int
        The fine grid about each kept hypothesis (half a coarse step either side).
    particles : int
        N of each short filter.
    cycles : float
        Length of the short filters in cycles of the model's mean cadence.
    heading_spread : float
        Degrees (sd): the short filters' initial spread in heading.
    root_spread : float
        Metres (sd, on the floor): their initial spread in position.
    """

    headings: int = 24
    phases: int = 12
    frames: int = 8
    score_cycles: float = 0.6
    keep: int = 4
    fine_headings: int = 5
    fine_phases: int = 5
    particles: int = 500
    cycles: float = 1.0
    heading_spread: float = 8.0
    root_spread: float = 0.1


class Footprint(NamedTuple):
    """The walker's foreground in one frame: ``bottom`` and ``top`` rows, ``column`` of its centroid, ``area``."""

    bottom: float
    top: float
    column: float
    area: float


class Found(NamedTuple):
    """What the search found.

    Parameters
    ----------
    start : InitialState
    report : dict of str to ndarray
        The ``init_*`` keys of ``result.npz``.
    foreground : ForegroundModel
        The clip's foreground (the tracker reuses it).
    """

    start: InitialState
    report: dict
    foreground: object


def footprints(foreground, frames, width, height):
    """The walker's :class:`Footprint` in ``frames``; TrackingError naming the frames without one.

    Parameters
    ----------
    foreground : ForegroundModel
    frames : range
    width, height : int
        The image's size.
    """
    out, empty = [], []
    for t in frames:
        mask = foreground.mask(t)
        fg = foreground[t]
        if mask is None or fg.area < MIN_AREA_FRACTION * width * height or \
                fg.bottom - fg.top < MIN_HEIGHT_FRACTION * height:
            empty.append(t)
            continue
        cols = np.nonzero(mask)[1]
        out.append(Footprint(fg.bottom, fg.top, float(cols.mean()) + 0.5, fg.area))
    if empty:
        raise TrackingError(
            f"no walker found in frames {frames.start}-{frames.stop - 1} (no foreground of a person in frames "
            f"{_ranges(empty)}): start the clip where the walker is in full view (trim it, or --frames from there), "
            "or give the frame-0 pose in the init file")
    return out


#: A person's stature, metres, and the range of image heights a candidate may have about it (occlusion,
#: a smaller or larger person, a skeleton of another size).
STATURE = 1.7
STATURE_RANGE = (0.5, 1.6)
#: Seconds the lock-on follows the walker through: what the search reads (its short filters run about a
#: cycle); later frames are the tracker's to focus.
LOCK_SECONDS = 1.5


def person_candidates(mask, camera, floor):
    """Groups of foreground components that could be one person standing on the floor.

    Components whose columns overlap form a group (a head, arms or feet the
    mask separates). A group is a candidate when its lowest row is below the
    horizon and its image height is that of a person of about
    :data:`STATURE` standing there (within :data:`STATURE_RANGE`): a person on
    a box, a branch or a flare is not.

    Parameters
    ----------
    mask : ndarray, shape (H, W), bool
    camera : PinholeCamera
    floor : float

    Returns
    -------
    list of (area, (u0, v0, u1, v1))
        Largest first.
    """
    n, labels, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8))
    boxes = sorted((int(st[0]), int(st[0] + st[2] - 1), int(st[1]), int(st[1] + st[3] - 1), int(st[4]))
                   for st in stats[1:n])
    groups = []
    for x0, x1, y0, y1, area in boxes:
        if groups and x0 <= groups[-1][1]:
            g = groups[-1]
            groups[-1] = [g[0], max(g[1], x1), min(g[2], y0), max(g[3], y1), g[4] + area]
        else:
            groups.append([x0, x1, y0, y1, area])
    out = []
    for x0, x1, y0, y1, area in groups:
        column, bottom = 0.5 * (x0 + x1), y1 + 0.5
        try:
            foot = floor_point(camera, column, bottom, floor)
        except TrackingError:
            continue
        head = camera.project((foot + [0.0, 0.0, STATURE])[None])[0][0]
        expected = bottom - head[1]
        if STATURE_RANGE[0] * expected <= bottom - (y0 - 0.5) <= STATURE_RANGE[1] * expected:
            out.append((area, (float(x0), float(y0), float(x1), float(y1))))
    return sorted(out, key=lambda c: -c[0])


def lock_on(foreground, camera, floor, frames):
    """Focus ``foreground`` on the largest person candidate of the first frame, then follow it (its box).

    Returns the number of candidates in the first frame (0: nothing was
    focused, the foreground stays whole).
    """
    mask = foreground.mask(frames[0])
    found = [] if mask is None else person_candidates(mask, camera, floor)
    if not found:
        return 0
    box = found[0][1]
    foreground.forget()   # frame 0 was made whole, before the lock
    for t in frames:
        foreground.focus(_widened(box), frame=t)
        m = foreground.mask(t)
        if m is None:
            continue
        rows, cols = np.nonzero(m.any(axis=1))[0], np.nonzero(m.any(axis=0))[0]
        new = (float(cols.min()), float(rows.min()), float(cols.max()), float(rows.max()))
        # A box that grows by a quarter in a frame has taken in someone else (the walker passing below
        # or beside another person): keep the walker's.
        if new[3] - new[1] <= 1.25 * (box[3] - box[1]):
            box = new
    return len(found)


def _widened(box):
    """The focus about a walker's foreground box, as the tracker's about its joints' box."""
    u0, v0, u1, v1 = box
    return focus_box(np.array([[u0, v0], [u1, v1]]))


def _ranges(ts):
    """``[0, 1, 2, 5]`` as ``"0-2, 5"``."""
    parts, a = [], None
    for i, t in enumerate(ts):
        if a is None:
            a = t
        if i + 1 == len(ts) or ts[i + 1] != t + 1:
            parts.append(f"{a}" if a == t else f"{a}-{t}")
            a = None
    return ", ".join(parts)


def travel(foreground, camera, floor, frames, width, height, min_distance=0.25):
    """The walker's way over the floor from its footprints: (heading, its sd), radians, or None.

    Each frame's footprint (the foreground's centroid column on its lowest
    row) is put on the floor; a straight line fitted through them over time
    gives the direction of travel and, from the residuals, its uncertainty
    (at least 5 degrees: the footprint follows the stance foot, not the
    root). None when the walker moved less than ``min_distance`` metres or
    fewer than 6 frames show it.
    """
    points = []
    for t in frames:
        try:
            f = footprints(foreground, range(t, t + 1), width, height)[0]
            points.append((t, *floor_point(camera, f.column, f.bottom, floor)[:2]))
        except TrackingError:
            continue
    if len(points) < 6:
        return None
    t, xy = np.array(points)[:, 0], np.array(points)[:, 1:]
    A = np.column_stack([t - t.mean(), np.ones_like(t)])
    coef, *_ = np.linalg.lstsq(A, xy, rcond=None)
    v = coef[0]
    speed = float(np.hypot(*v))
    if speed * np.ptp(t) < min_distance:
        return None
    residual = xy - A @ coef
    normal = np.array([-v[1], v[0]]) / speed
    slope_var = float(((residual @ normal) ** 2).sum() / max(len(t) - 2, 1) / ((t - t.mean()) ** 2).sum())
    return float(np.arctan2(v[1], v[0])), max(float(np.sqrt(slope_var)) / speed, np.radians(5))


def floor_point(camera, u, v, floor):
    """World point (3,) on the floor Z = ``floor`` seen at pixel (u, v); TrackingError above the horizon."""
    K, R, t = (np.asarray(a, dtype=np.float64) for a in (camera.K, camera.R, camera.t))
    centre = -R.T @ t
    ray = R.T @ np.linalg.solve(K, [u, v, 1.0])
    if ray[2] >= -1e-9 or (floor - centre[2]) / ray[2] <= 0:
        raise TrackingError(f"the walker's lowest image point (row {v:.0f}) is not below the horizon: the camera "
                            "(height, tilt or horizon row) or the floor does not fit the footage")
    return centre + (floor - centre[2]) / ray[2] * ray


def heading_of(rotation):
    """Degrees, counter-clockwise from world +X seen from above, of the way a root rotation (file axes) faces.

    The body's forward is the file's +Z (BVH) turned by the root; the same
    measure applies to a truth's root rotation, so headings compare.
    """
    forward = BVH_TO_BLENDER @ (np.asarray(rotation, dtype=np.float64) @ [0.0, 0.0, 1.0])
    return float(np.degrees(np.arctan2(forward[1], forward[0])))


def heading_rotation(heading):
    """Root rotations (n, 3, 3) (or (3, 3) for one heading), file axes, upright and facing world ``heading`` radians."""
    # Turning about the file's Y (up) by a turns the forward +Z to (sin a, 0, cos a): world (sin a, -cos a, 0),
    # whose heading is a - 90 degrees.
    a = np.asarray(heading, dtype=np.float64)
    # (n, 1): one axis, n rotations (newer scipy reads a flat array as one rotation's angles).
    R = Rotation.from_euler("y", a.reshape(-1, 1) + np.pi / 2).as_matrix()
    return R[0] if a.ndim == 0 else R


class _Scorer:
    """The search's view of a clip: a body geometry and the tracker's terms without the appearance term."""

    def __init__(self, problem, options):
        self.problem, self.options = problem, options
        # The prior's mean motion: every step zero, so a hypothesis is carried, not scattered.
        still = replace(options.noise, coeff_step=0.0, phase_step=0.0, speed_step=0.0, root_step=0.0,
                        gait_root_step=0.0, rotation_step=(0.0, 0.0, 0.0), scale_step=0.0)
        self.still = replace(options, noise=still, resample_threshold=1e-12, baseline=None)
        probe = Tracker(problem, replace(self.still, particles=1), skip=("appearance",))
        self.geometry, self.dynamics = probe.geometry, probe.dynamics
        self.speed = mean_speed(problem.model, problem.fps)
        self.floor = float(problem.floor)

    def particles(self, heading, phase, root_world, scale):
        """:class:`Particles` of hypotheses (n,) at the model's mean walk and cadence; root in world axes (n, 3)."""
        n = len(heading)
        q = self.problem.model.n_components_
        return Particles(root=np.asarray(root_world) @ BVH_TO_BLENDER, rotation=self.standing(heading, phase),
                         coeffs=np.zeros((n, q)), phase=np.asarray(phase) % 1.0, speed=np.full(n, self.speed),
                         scale=np.asarray(scale, dtype=np.float64))

    def standing(self, heading, phase):
        """Root rotations (n, 3, 3) facing world ``heading`` (n,) radians, tilted as the model's pelvis at ``phase``.

        A hypothesis is the model's mean walk, its pelvis included (upright for a model
        without the tilt curve); the dynamics then carry the tilt along.
        """
        tilt = self.dynamics.model_tilt(np.asarray(phase) % 1.0)
        return heading_rotation(np.asarray(heading, dtype=np.float64)) @ tilt

    def image_extent(self, p):
        """Each hypothesis's image centre column, feet row and head row, (3, n), and its lowest point's height (n,)."""
        geo = self.geometry
        pose = geo.pose(self.dynamics.angles_of(p.phase, p.coeffs), p.root, p.rotation, p.scale)
        low, row, top = geo.extremes(pose)
        u = project(geo.camera.K, geo.axes(pose))[0]
        return np.stack([u.mean(axis=(0, 1)), row, top]), low

    def place(self, heading, phase, footprint, iterations=4):
        """Root floor positions and sizes meeting ``footprint`` (Gauss-Newton on x, y, S); world roots (n, 3), S (n,)."""
        n = len(heading)
        target = np.array([footprint.column, footprint.bottom, footprint.top])[:, None]
        guess = floor_point(self.geometry.camera, footprint.column, footprint.bottom, self.floor)
        # The root's height over the lowest point at S = 1 (the body scales about its root).
        ones = np.ones(n)
        _, low = self.image_extent(self.particles(heading, phase, np.zeros((n, 3)), ones))
        lift = -low
        x = np.column_stack([np.full(n, guess[0]), np.full(n, guess[1]), ones])     # (n, 3): x, y, S

        def extent(x):
            root = np.column_stack([x[:, 0], x[:, 1], self.floor + x[:, 2] * lift])
            return self.image_extent(self.particles(heading, phase, root, x[:, 2]))[0]

        steps = np.array([0.05, 0.05, 0.02])
        for _ in range(iterations):
            r = extent(x) - target                                                    # (3, n)
            J = np.stack([(extent(x + steps[k] * np.eye(3)[k]) - target - r) / steps[k] for k in range(3)], axis=-1)
            J = np.moveaxis(J, 1, 0)                                                  # (n, 3 residuals, 3 params)
            JtJ = J.transpose(0, 2, 1) @ J + 1e-3 * np.eye(3)
            dx = -np.linalg.solve(JtJ, (J.transpose(0, 2, 1) @ r.T[..., None]))[..., 0]
            x = x + np.clip(dx, [-1.0, -1.0, -0.1], [1.0, 1.0, 0.1])
            x[:, 2] = np.clip(x[:, 2], *SCALE_RANGE)
        root = np.column_stack([x[:, 0], x[:, 1], self.floor + x[:, 2] * lift])
        return root, x[:, 2]

    def cloud(self, heading, phase, root, scale, search, rng):
        """A short filter's initial cloud about one hypothesis (world root (3,)): :class:`Particles`.

        Wide in heading (``search.heading_spread``), as the grid's heading is
        its least certain part; the rest as :class:`~.state.NoiseLevels`
        spreads a start (phase, coefficients, root, size) and about the vertical.
        """
        n, nz = search.particles, self.options.noise
        sigma = np.asarray(self.problem.model.sigma_)
        p = self.particles(heading + np.radians(search.heading_spread) * rng.standard_normal(n),
                           phase + nz.init_phase * rng.standard_normal(n),
                           root + search.root_spread * rng.standard_normal((n, 3)) * [1.0, 1.0, 0.0],
                           scale * (1.0 + nz.init_scale * rng.standard_normal(n)))
        return replace(p, coeffs=nz.init_coeff * sigma * rng.standard_normal((n, sigma.size)))

    def smoothed(self, cloud, weight):
        """The :class:`InitialState` of the initial ``cloud`` weighted by ``weight`` (n,), summing to 1."""
        forward = np.einsum("ij,njk,k->ni", BVH_TO_BLENDER, cloud.rotation, [0.0, 0.0, 1.0])
        z = weight @ (forward[:, 0] + 1j * forward[:, 1])
        phase = float(np.angle(weight @ np.exp(2j * np.pi * cloud.phase)) / (2 * np.pi) % 1.0)
        return InitialState(coeffs=weight @ cloud.coeffs, phase=phase, speed=self.speed, root=weight @ cloud.root,
                            rotation=self.standing([np.angle(z)], [phase])[0],
                            scale=float(weight @ cloud.scale))

    def score(self, heading, phase, root, scale, n_frames):
        """Log-density of each hypothesis summed over frames 1..n_frames-1 under its mean motion, (n,)."""
        p = self.particles(heading, phase, root, scale)
        tracker = Tracker(self.problem, replace(self.still, particles=len(heading)), skip=("appearance",))
        with tracker:
            tracker.begin(p)
            for _ in range(min(n_frames, tracker.n_frames)):
                tracker.step()
            return tracker.log_weights.copy()


def _start(scorer, heading, phase, root, scale):
    """The :class:`InitialState` of one hypothesis (world root (3,))."""
    phase = float(phase % 1.0)
    return InitialState(coeffs=np.zeros(scorer.problem.model.n_components_), phase=phase,
                        speed=scorer.speed, root=np.asarray(root) @ BVH_TO_BLENDER,
                        rotation=scorer.standing([heading], [phase])[0],
                        scale=float(scale))


def find_walker(problem, options=TrackerOptions(), search=SearchOptions(), progress=None):
    """The walker's start from the first frames (module docstring).

    Parameters
    ----------
    problem : Problem
        Its ``start`` is not read; it needs ``floor``.
    options : TrackerOptions
        The tracker's (its terms, shadows and seed).
    search : SearchOptions
    progress : callable, optional
        Called with (fraction done, what) as the search goes.

    Returns
    -------
    Found

    Raises
    ------
    TrackingError
        No walker in frames 0..K-1, no floor, a walker above the horizon.
    """
    steps = search_steps(problem, options, search)
    while True:
        try:
            fraction, what = next(steps)
        except StopIteration as done:
            return done.value
        if progress is not None:
            progress(fraction, what)


def search_steps(problem, options=TrackerOptions(), search=SearchOptions()):
    """:func:`find_walker` step by step: a generator of (fraction, what) that returns the :class:`Found`.

    For a modal job (Blender's Find Walker): closing the generator stops the
    search between steps.
    """
    tic, cpu = time.perf_counter(), time.process_time()
    if problem.floor is None or not np.isfinite(problem.floor):
        raise TrackingError(f"{problem.source}: the walker search needs the floor (the init's 'floor')")
    if options.baseline == "no-model":
        raise TrackingError("the walker search needs the model (not the no-model baseline); give a pose in the init")
    n_frames = min(search.frames, len(problem.frames))
    w, h = problem.camera.resolution
    foreground = problem.foreground or ForegroundModel(problem.frames, shadows=options.shadows, fps=problem.fps)
    problem = replace(problem, foreground=foreground)
    yield 0.0, "foreground"
    if options.focus:
        # Another person or moving clutter is not the walker (the real clip's man on a box). A re-find
        # searches a window of the tracker's own foreground (refind.py), whose first frame is already
        # focused on the tracker's walker: the lock-on follows that one.
        lock_on(foreground, problem.camera, problem.floor, range(min(len(problem.frames), int(np.ceil(LOCK_SECONDS * problem.fps)))))
    seen = footprints(foreground, range(n_frames), w, h)
    scorer = _Scorer(problem, options)

    scored = min(len(problem.frames), max(n_frames, int(round(search.score_cycles / scorer.speed))))
    cycle = int(np.ceil(search.cycles / scorer.speed)) + 1
    length = min(len(problem.frames), max(cycle, scored))
    way = travel(foreground, problem.camera, problem.floor, range(length), w, h)

    # Coarse grid over heading x phase, each hypothesis placed on the footprint; with the walker's travel
    # measured, only the headings near it.
    H, P = search.headings, search.phases
    heading = np.repeat(np.arange(H) * 2 * np.pi / H, P)
    phase = np.tile(np.arange(P) / P, H)
    if way is not None:
        near = np.abs((heading - way[0] + np.pi) % (2 * np.pi) - np.pi) <= max(3 * way[1], np.radians(30))
        heading, phase = heading[near], phase[near]
    root, scale = scorer.place(heading, phase, seen[0])
    yield 0.1, "coarse grid"
    score = scorer.score(heading, phase, root, scale, scored)
    i = int(np.argmax(score))

    yield 0.3, "fine grid"
    if way is not None:
        # The travel's heading and the grid's, each with the legs swapped (half a cycle) or not.
        headings = [way[0]] + ([heading[i]] if abs((heading[i] - way[0] + np.pi) % (2 * np.pi) - np.pi) >
                                np.radians(5) else [])
    else:
        # The silhouette's ambiguities of the best: the heading mirrored in the viewing ray (front and back)
        # and turned around.
        centre = -np.asarray(problem.camera.R).T @ np.asarray(problem.camera.t)
        view = float(np.arctan2(root[i, 1] - centre[1], root[i, 0] - centre[0]))
        mirrored = 2 * view + np.pi - heading[i]
        headings = [heading[i], heading[i] + np.pi, mirrored, mirrored + np.pi]
    modes = [(hh, pp) for hh in headings for pp in (phase[i], phase[i] + 0.5)]
    dh = (np.arange(search.fine_headings) - (search.fine_headings - 1) / 2) * (2 * np.pi / H) / max(
        search.fine_headings - 1, 1)
    dp = (np.arange(search.fine_phases) - (search.fine_phases - 1) / 2) * (1.0 / P) / max(search.fine_phases - 1, 1)
    fh = np.concatenate([hh + np.repeat(dh, dp.size) for hh, _ in modes]) % (2 * np.pi)
    fp = np.concatenate([pp + np.tile(dp, dh.size) for _, pp in modes]) % 1.0
    froot, fscale = scorer.place(fh, fp, seen[0])
    fscore = scorer.score(fh, fp, froot, fscale, scored)
    per = dh.size * dp.size
    best = [k * per + int(np.argmax(fscore[k * per:(k + 1) * per])) for k in range(len(modes))]
    # The two best headings, each with both phases (the legs' swap shows only in the appearance over time).
    by_heading = np.array([max(fscore[best[2 * k]], fscore[best[2 * k + 1]]) for k in range(len(modes) // 2)])
    best = [best[2 * k + j] for k in np.argsort(-by_heading)[:max(1, search.keep // 2)] for j in (0, 1)]

    # Short filters with every term over about a cycle, each from a cloud spread wide in heading about its
    # hypothesis; the largest evidence wins, and its frame-0 state is the posterior of the initial particles
    # whose descendants survive to the end (the filter's genealogy: a smoothed frame-0 state).
    short = replace(options, particles=search.particles)
    calibrated = replace(problem, start=_start(scorer, fh[best[0]], fp[best[0]], froot[best[0]], fscale[best[0]]))
    evidence, starts = [], []
    for k, i in enumerate(best):
        yield 0.4 + 0.6 * k / len(best), f"hypothesis {k + 1}/{len(best)}"
        # One sigma_0 for all (calibrated from the best on the grid): the evidences compare.
        with Tracker(calibrated, short) as tracker:
            rng = np.random.default_rng([options.seed, 3, k])
            cloud = scorer.cloud(fh[i], fp[i], froot[i], fscale[i], search, rng)
            tracker.begin(cloud)
            ancestor = np.arange(search.particles)
            for f in range(length):
                if f % 8 == 7:
                    yield 0.4 + 0.6 * (k + f / length) / len(best), f"hypothesis {k + 1}/{len(best)}, frame {f + 1}"
                tracker.step()
                parents = tracker.previous_samples[1]
                if parents is not None:
                    ancestor = ancestor[parents]
            evidence.append(float(np.sum(tracker.result()["log_evidence"])))
            w = np.exp(tracker.log_weights - tracker.log_weights.max())
            starts.append(scorer.smoothed(cloud, np.bincount(ancestor, weights=w / w.sum(),
                                                              minlength=search.particles)))
    win = int(np.argmax(evidence))
    start = starts[win]
    world_root = start.root @ BVH_TO_BLENDER.T
    seconds = time.perf_counter() - tic
    report = {
        "init_heading": np.float64(heading_of(start.rotation)),
        "init_phase": np.float64(start.phase),
        "init_position": world_root,
        "init_scale": np.float64(start.scale),
        "init_score": np.float64(evidence[win]),
        "init_seconds": np.float64(seconds),
        # The process's CPU seconds (both weighing threads): on a shared machine the wall clock is longer.
        "init_cpu_seconds": np.float64(time.process_time() - cpu),
        "init_frames": np.int64(length),
        "init_travel": np.array([np.degrees(way[0]), np.degrees(way[1])]) if way is not None else np.full(2, np.nan),
        # Every kept hypothesis: heading (deg), phase, its score on the grid and its short filter's evidence.
        "init_candidates": np.array([[heading_of(st.rotation), st.phase, fscore[i], e]
                                     for st, i, e in zip(starts, best, evidence)]),
    }
    return Found(start, report, foreground)


def with_start(problem, options=TrackerOptions(), search=SearchOptions(), progress=None):
    """``problem`` with a start (found by :func:`find_walker` when it has none) and the ``init_*`` report ({} if given)."""
    if problem.start is not None:
        return problem, {}
    found = find_walker(problem, options, search, progress)
    return replace(problem, start=found.start, foreground=found.foreground), found.report
