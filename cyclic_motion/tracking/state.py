"""The tracker's state, its prior dynamics and its initialisation.

State (paper §3): phi = (c, psi, rho, tau, theta^g) with c the q model
coefficients, psi the phase in cycles, rho the speed in cycles per video frame,
tau the root translation (the footage file's axes, BVH: Y up, metres) and
theta^g the root rotation, held as a rotation matrix (file axes) so that the
random walk has no gimbal lock (CMU root Euler angles have the heading as
their middle angle); it is reported as Euler angles in the footage's
rotation order.

Dynamics, per video frame, all increments Gaussian and independent:

* ``c' = a c + sqrt(1 - a^2) sigma eps`` with ``a = sqrt(1 - coeff_step^2)``:
  a random walk with steps of ``coeff_step`` prior sigmas per frame whose
  stationary law is the model's prior N(0, diag(sigma^2)) ("c held to its prior");
* ``psi' = psi + rho + phase_step eps`` (mod 1),
  ``rho' = rho + speed_reversion (rho_0 - rho) + speed_step eps``: a cadence
  that wanders about its initial value rho_0 (stationary spread
  ``speed_step / sqrt(2 speed_reversion)``, 8 %), not away from it;
* ``theta' = exp([rotation_step eps]_x) theta`` (small rotation about file axes);
* translation, the paper's prior: ``tau' = tau + root_step eps``; with
  ``gait=True`` (the tracker's default) a
  :class:`~cyclic_motion.core.foot_contact.FootContact` moves it:
  ``tau' = tau + d + gait_root_step eps`` with d the horizontal displacement
  that keeps the stance foot's contact point where it was between the old and
  the new pose. Stride and walking direction then come from the pose (leg
  swing, pelvis rotation), not from the model's training stride, which for a
  new subject can be far off.

The "no-model" baseline replaces (c, psi, rho) by the tracked joint angles
themselves, each a random walk with the typical per-frame change of that
channel in the model's mean walk (RMS over phase of d mu / d psi times the
mean speed) as its step.
"""

from dataclasses import dataclass, fields, replace

import numpy as np
from scipy.spatial.transform import Rotation

from ..core import fourier
from ..core.errors import TrackingError
from ..core.foot_contact import GRAVITY, SPEED_BLEND, TAKE_OFF_G, TAKE_OFF_SPEED, flight_step
from ..core.root_travel import tilt_at


@dataclass(frozen=True)
class NoiseLevels:
    """Standard deviations of the prior's increments (per frame) and of the initial state.

    Parameters
    ----------
    coeff_step : float
        Coefficient step, in prior sigmas per frame.
    phase_step : float
        Cycles per frame.
    speed_step : float
        Cycles per frame, per frame.
    root_step : float
        Metres per frame per axis (the paper's free random walk on tau).
    gait_root_step : float
        Metres per frame per axis around the planted foot's translation.
    speed_reversion : float
        Fraction of its distance to the initial speed the speed returns per frame.
    rotation_step : tuple of float
        Radians per frame about the file's X, Y (vertical: heading), Z axes.
        The heading's is the smallest: with foot contact the root travels the
        way the body faces, and in a side view a heading error turns travel
        into depth, which the image hardly measures.
    scale_step : float
        Relative step per frame of the body's scale S (with ``scale``).
    tilt_reversion : float
        Fraction of the root's tilt (pitch and roll, not the heading) taken
        back each frame, at 30 frames/s (the same fade per second at other
        rates, :func:`tilt_rate_per_frame`), to the model's tilt at the particle's phase (the
        training walks' pelvis, ``CyclicMotionModel.root_tilt_curve_``), after
        the rotation's step. The image hardly sees a lean along the viewing
        ray: without the pull the body rocked towards and away from the camera
        by 10 degrees about the planted foot, 0.2-0.3 m of depth at the head
        (docs/TRACKING.md, *tilt*). 0, or a model without the curve: a free
        random walk, as in the paper.
    init_coeff, init_phase, init_speed, init_root, init_rotation, init_scale : float
        Initial-state spread: prior sigmas, cycles, fraction of the speed,
        metres per axis, radians per axis, fraction of the scale.
    """

    coeff_step: float = 0.1
    phase_step: float = 0.004
    speed_step: float = 0.0005
    root_step: float = 0.04
    gait_root_step: float = 0.012
    speed_reversion: float = 0.02
    rotation_step: tuple = (0.01, 0.004, 0.01)
    scale_step: float = 0.002
    tilt_reversion: float = 0.1
    init_coeff: float = 0.25
    init_phase: float = 0.03
    init_speed: float = 0.05
    init_root: float = 0.03
    init_rotation: float = 0.03
    init_scale: float = 0.05


@dataclass
class Particles:
    """N particles, N first.

    Parameters
    ----------
    root : ndarray, shape (N, 3)
    rotation : ndarray, shape (N, 3, 3)
    coeffs : ndarray, shape (N, q), optional
    phase, speed : ndarray, shape (N,), optional
    angles : ndarray, shape (N, m_s), optional
        The no-model baseline's state instead of (c, psi, rho).
    scale : ndarray, shape (N,), optional
        The body's global scale S (the person's size over the skeleton's), with ``scale``.
    tracked : ndarray, shape (N, m_s), float32, optional
        Cache, not state: the tracked-channel angles of (c, psi), as
        :class:`~cyclic_motion.tracking.pose_batch.ModelAngles` returns them.
        The dynamics fill it where they evaluate the model anyway, so that the
        likelihood does not evaluate it again.
    velocity : ndarray, shape (N, 3), optional
        Root velocity, metres per frame (with foot contact and the floor):
        horizontally the planted foot's displacement averaged over the last
        frames on the ground, vertically the stance height's (or in the air
        the ballistic) speed.
    airborne : ndarray of bool, shape (N,), optional
        No foot down (the flight phase), with ``velocity``.
    feet : ndarray, shape (N, 2, 3), float32, optional
        Cache, not state: each foot's lowest sample of :meth:`FootContact.points
        <cyclic_motion.core.foot_contact.FootContact.points>` for these
        particles (:meth:`~cyclic_motion.core.foot_contact.FootContact.candidates`),
        N first (so that :meth:`take` carries it), so that the next frame's foot
        contact need not redo this frame's feet kinematics. All the next frame
        reads of the 2 S samples: resampling copies 2 of them, not 2 S.
    feet_rows : ndarray of int, shape (N, 2), optional
        With ``feet``: those samples' rows among the 2 S.

    The caches are trusted as they are: a copy with another pose (``replace``
    of ``phase``, ``coeffs`` or ``rotation``) must drop them.
    """

    root: np.ndarray
    rotation: np.ndarray
    coeffs: np.ndarray = None
    phase: np.ndarray = None
    speed: np.ndarray = None
    angles: np.ndarray = None
    scale: np.ndarray = None
    velocity: np.ndarray = None
    airborne: np.ndarray = None
    tracked: np.ndarray = None
    feet: np.ndarray = None
    feet_rows: np.ndarray = None

    def take(self, index):
        """The particles at ``index`` (resampling, blocks): every field is N first."""
        pick = {f.name: (None if (v := getattr(self, f.name)) is None else v[index]) for f in fields(self)}
        return replace(self, **pick)


@dataclass(frozen=True)
class InitialState:
    """A single initial state (the user's manual initialisation).

    Parameters
    ----------
    coeffs : ndarray, shape (q,)
    phase : float
    speed : float
        Cycles per frame.
    root : ndarray, shape (3,)
        File axes.
    rotation : ndarray, shape (3, 3)
    scale : float
        The body's size over the skeleton's (with ``scale`` in the state): 1 from
        a hand-made pose, measured by the walker search.
    """

    coeffs: np.ndarray
    phase: float
    speed: float
    root: np.ndarray
    rotation: np.ndarray
    scale: float = 1.0


#: Frame rate at which ``NoiseLevels.tilt_reversion`` is the fraction per frame (the tuning clips').
TILT_REFERENCE_FPS = 30.0


def tilt_rate_per_frame(rate, fps, reference=TILT_REFERENCE_FPS):
    """The fraction of the tilt's deviation to take back per frame at ``fps``: the same fade per second.

    ``rate`` is the fraction per frame at ``reference`` frames/s; at another
    rate the deviation fades by ``(1 - rate) ** (reference / fps)`` a frame, so
    that a 60 fps clip holds the tilt no harder per second than a 30 fps one.
    At the reference rate (or without a frame rate) ``rate`` is used as given.
    """
    if not fps or fps <= 0 or fps == reference:
        return float(rate)
    return 1.0 - (1.0 - float(rate)) ** (reference / float(fps))


#: Phase steps of the tilt table the dynamics look the model's tilt up in (a 1/512 cycle at most off).
TILT_TABLE = 256


def tilt_table(curve, size=TILT_TABLE):
    """The model's tilt curve resampled on a fine periodic phase grid, by spherical interpolation.

    Parameters
    ----------
    curve : ndarray, shape (B, 3, 3)
        Bin k's mean tilt, taken at the bin's centre (k + 0.5) / B
        (:func:`~cyclic_motion.core.root_travel.tilt_curve`).
    size : int

    Returns
    -------
    ndarray, shape (size, 3, 3)
        Entry j is the tilt at phase (j + 0.5) / size.
    """
    return tilt_at(curve, (np.arange(size) + 0.5) / size)


def _table_index(phase, size):
    return np.floor(np.mod(phase, 1.0) * size).astype(np.int64) % size


def follow_tilt(rotation, before, after, table, rate):
    """Root rotations carried along the model's tilt from phase ``before`` to ``after``, their deviation shrunk.

    A rotation R is a heading, a deviation and the model's tilt at its phase,
    R = Y(yaw) D T*(phase). The phase's step carries it to Y(yaw) D T*(after)
    (the pelvis rocks with the gait); then D's tilt is shrunk: R's up axis as
    T*(after) leaves it is turned a fraction ``rate`` of the way to the
    vertical, about their common normal, a horizontal axis, so the heading does
    not move.

    Parameters
    ----------
    rotation : ndarray, shape (n, 3, 3)
        File axes (Y up).
    before, after : ndarray, shape (n,)
        The particles' phases at the last frame and now.
    table : ndarray, shape (K, 3, 3)
        :func:`tilt_table`.
    rate : float
        Fraction of the deviation's tilt removed (0: none, 1: all).

    Returns
    -------
    ndarray, shape (n, 3, 3)
    """
    size = table.shape[0]
    t0, t1 = table[_table_index(before, size)], table[_table_index(after, size)]
    # D's up axis: R T*(before)^-1 is a pure heading exactly when D is, its up axis then +Y
    up = np.einsum("nij,nj->ni", rotation, t0[:, 1])
    # the turn about the horizontal unit axis a = up x Y / |up x Y| by rate * angle (Rodrigues' formula)
    ax, az = -up[:, 2], up[:, 0]
    sin = np.sqrt(ax * ax + az * az)
    angle = rate * np.arctan2(sin, up[:, 1])
    safe = np.maximum(sin, 1e-300)
    ax, az = ax / safe, az / safe
    s, c = np.sin(angle), 1.0 - np.cos(angle)
    turn = np.empty_like(rotation)
    turn[:, 0, 0] = 1.0 - c * az * az
    turn[:, 0, 1] = -s * az
    turn[:, 0, 2] = c * ax * az
    turn[:, 1, 0] = s * az
    turn[:, 1, 1] = 1.0 - c * (ax * ax + az * az)
    turn[:, 1, 2] = -s * ax
    turn[:, 2, 0] = c * ax * az
    turn[:, 2, 1] = s * ax
    turn[:, 2, 2] = 1.0 - c * ax * ax
    # the turn, then the carry along the curve (T*(before)^-1 T*(after)) on the tilt's side
    return turn @ rotation @ (np.swapaxes(t0, 1, 2) @ t1)


def small_rotations(rng, n, scale):
    """n random rotation matrices exp([w]_x), w ~ N(0, diag(scale^2)), shape (n, 3, 3)."""
    w = rng.standard_normal((n, 3)) * np.asarray(scale, dtype=np.float64)
    return Rotation.from_rotvec(w).as_matrix()


def project_pose(model, pose, channels, pose_noise=0.1, n_phase=256):
    """MAP (coefficients, phase) of one pose from the tracked channels.

    :meth:`CyclicMotionModel.project_pose` trusts the pose to the training
    residual (``noise_variance_``, about 1 degree) over every channel; a new
    subject differs from the training subjects by far more, and then free
    coefficients buy a wrong phase (0.1-0.2 cycles off on subjects 02 and 05).
    Here the residual is taken as ``pose_noise`` radians per channel and only
    the channels that move the tracked limbs count; the phase is the best of
    a grid of ``n_phase``.

    Parameters
    ----------
    model : CyclicMotionModel
    pose : ndarray, shape (m,)
        Model channel order.
    channels : sequence of str
    pose_noise : float
    n_phase : int

    Returns
    -------
    coeffs : ndarray, shape (q,)
    phase : float
    """
    idx = [model.channels_.index(c) for c in channels]
    grid = np.arange(n_phase) / n_phase
    b = fourier.basis(grid, model.mean_coef_.shape[1])
    mu = b @ model.mean_coef_[idx].T                                     # (G, m_s)
    V = np.einsum("qmf,gf->gqm", model.components_coef_[:, idx], b)      # (G, q, m_s)
    r = np.mod(np.asarray(pose)[idx][None] - mu + np.pi, 2 * np.pi) - np.pi
    s2 = pose_noise**2
    A = np.einsum("gqm,gpm->gqp", V, V) / s2 + np.diag(1.0 / model.sigma_**2)[None]
    c = np.linalg.solve(A, (np.einsum("gqm,gm->gq", V, r) / s2)[..., None])[..., 0]
    res = r - np.einsum("gq,gqm->gm", c, V)
    cost = (res**2).sum(axis=1) / s2 + ((c / model.sigma_) ** 2).sum(axis=1)
    k = int(np.argmin(cost))
    return c[k], float(grid[k])


def initial_state(model, pose_angles, root, rotation, fps, noise, rng, channels=None):
    """The initial state of rendered footage: truth frame 0 plus stated noise.

    The pose is projected onto the model (coefficients and phase); noise of
    :class:`NoiseLevels` (``init_*``) is added to coefficients, phase, root
    translation and rotation, as a user's manual initialisation would err. The
    speed is the model's mean cadence (never the truth's).

    Parameters
    ----------
    model : CyclicMotionModel
    pose_angles : ndarray, shape (m,)
        Frame 0's angles in model channel order.
    root : ndarray, shape (3,)
    rotation : ndarray, shape (3, 3)
    fps : float
    noise : NoiseLevels
    rng : numpy.random.Generator
    channels : sequence of str, optional
        The tracked channels (:func:`project_pose`); all model channels by default.

    Returns
    -------
    InitialState
    """
    c, psi = project_pose(model, pose_angles, model.channels_ if channels is None else channels)
    q = model.n_components_
    return InitialState(
        coeffs=c + noise.init_coeff * model.sigma_ * rng.standard_normal(q),
        phase=float((psi + noise.init_phase * rng.standard_normal()) % 1.0),
        speed=mean_speed(model, fps),
        root=np.asarray(root, float) + noise.init_root * rng.standard_normal(3),
        rotation=small_rotations(rng, 1, noise.init_rotation)[0] @ np.asarray(rotation, float))


def mean_speed(model, fps):
    """The model's mean cadence in cycles per video frame."""
    if not (np.isfinite(model.period_seconds_) and model.period_seconds_ > 0):
        raise TrackingError("the model has no cycle duration to start the speed from")
    return 1.0 / (model.period_seconds_ * fps)


class ModelDynamics:
    """The eigen-walk prior: state (c, psi, rho, tau, theta^g).

    Parameters
    ----------
    model : CyclicMotionModel
    angles : callable
        ``angles(phase (N,), coeffs (N, q)) -> (N, m_s)``
        (:class:`~cyclic_motion.tracking.pose_batch.ModelAngles`).
    noise : NoiseLevels
    contact : FootContact, optional
        The root moves by what keeps the stance foot planted
        (:class:`~cyclic_motion.core.foot_contact.FootContact`); without it
        by the paper's free random walk.
    scale : bool
        The body's global scale S is part of the state: started at
        ``1 + init_scale eps``, ``S' = S (1 + scale_step eps)``. A person is
        rarely the skeleton's size; with the floor known the feet's image row
        gives the distance and the body's image height then its size.
    floor : float, optional
        The floor's height in the file's axes (Y; the world's Z): with
        ``contact`` and ``fps``, the flight phase (module docstring).
    fps : float, optional
        Video frames per second (gravity per frame).
    flight : callable, optional
        The flight phase's update compiled (the tracker's
        :func:`~cyclic_motion.tracking.kernels.flight_update`, the same
        numbers); by default :func:`~cyclic_motion.core.foot_contact.flight_step`
        and numpy.
    """

    #: Weight of the newest planted step in the horizontal velocity kept for the flight phase.
    VELOCITY_BLEND = 0.3

    def __init__(self, model, angles, noise, contact=None, scale=False, floor=None, fps=None, flight=None):
        self.model = model
        self.angles_of = angles
        self.noise = noise
        self.contact = contact
        self.scaled = bool(scale)
        self.floor = None if floor is None or not np.isfinite(floor) else float(floor)
        self.fps = fps
        self.flight = contact is not None and self.floor is not None and fps is not None and fps > 0
        self.compiled_flight = flight
        self.sigma = np.asarray(model.sigma_, dtype=np.float64)
        self.speed0 = None
        # models saved before the curve was learnt: the tilt stays a free random walk
        curve = getattr(model, "root_tilt_curve_", None)
        self.tilt_table = tilt_table(curve) if curve is not None and noise.tilt_reversion > 0 else None
        self.tilt_rate = tilt_rate_per_frame(noise.tilt_reversion, fps)

    def model_tilt(self, phase):
        """The model's pelvis tilt at each phase, (n, 3, 3) (:func:`tilt_table`); upright without the curve."""
        phase = np.asarray(phase, dtype=np.float64)
        if self.tilt_table is None:
            return np.broadcast_to(np.eye(3), phase.shape + (3, 3)).copy()
        return self.tilt_table[_table_index(phase, self.tilt_table.shape[0])]

    def init(self, start, n, rng):
        """n particles around ``start`` (:class:`InitialState`) with the ``init_*`` spreads.

        The caches (``tracked``, ``feet``) are filled: frame 0 is weighed from
        the angles and frame 1's foot contact starts from the feet.
        """
        nz = self.noise
        q = self.sigma.size
        self.speed0 = start.speed
        p = Particles(
            root=start.root + nz.init_root * rng.standard_normal((n, 3)),
            rotation=small_rotations(rng, n, nz.init_rotation) @ start.rotation,
            coeffs=start.coeffs + nz.init_coeff * self.sigma * rng.standard_normal((n, q)),
            phase=(start.phase + nz.init_phase * rng.standard_normal(n)) % 1.0,
            speed=start.speed * (1.0 + nz.init_speed * rng.standard_normal(n)),
            scale=start.scale * (1.0 + nz.init_scale * rng.standard_normal(n)) if self.scaled else None)
        if self.flight:
            # the velocity is unknown until the first planted step (NaN; vertical 0: standing on the floor)
            p = replace(p, velocity=np.full((n, 3), np.nan), airborne=np.zeros(n, dtype=bool))
        return self._cached(p)

    def adopt(self, p):
        """Particles made elsewhere (the walker search's hypotheses) as an initial cloud: caches filled.

        The cadence reverts to the cloud's median speed unless :meth:`init` set it.
        """
        if self.speed0 is None:
            self.speed0 = float(np.median(p.speed))
        if self.flight and p.velocity is None:
            # as at init: the velocity unknown until the first planted step, standing on the floor
            n = p.root.shape[0]
            p = replace(p, velocity=np.full((n, 3), np.nan), airborne=np.zeros(n, dtype=bool))
        return p if p.tracked is not None else self._cached(p)

    def first_poses(self, start):
        """The initial state's poses at frames 0 and 1 (the image terms' calibration).

        Frame 1 advances the phase by the speed and, with foot contact, the
        root by the planted foot.

        Returns
        -------
        list of (angles (1, m_s), root (1, 3), rotation (1, 3, 3), scale (1,) or None)
            ``scale`` is None for a start at the skeleton's size.
        """
        one = Particles(root=start.root[None], rotation=start.rotation[None], coeffs=start.coeffs[None],
                        phase=np.array([start.phase]), speed=np.array([start.speed]))  # frame 0
        nxt = replace(one, phase=np.array([start.phase + start.speed]))     # frame 1, root still frame 0's
        step = self.planted(one, nxt) * start.scale if self.contact is not None else 0.0
        nxt = replace(nxt, root=nxt.root + step)
        scale = None if start.scale == 1.0 else np.array([start.scale])
        return [(self.angles(p), p.root, p.rotation, scale) for p in (one, nxt)]

    def _cached(self, p):
        """``p`` with its caches (``tracked``, and ``feet`` with foot contact) filled."""
        return self._cached_points(p)[0]

    def _cached_points(self, p):
        """:meth:`_cached` and the feet's samples it took the candidates from, (2 S, 3, N) (None without foot contact)."""
        tracked = self.angles_of(p.phase, p.coeffs)
        if self.contact is None:
            return replace(p, tracked=tracked), None
        points = self.contact.points(tracked, p.rotation)
        rows, lowest = self.contact.candidates(points)
        return replace(p, tracked=tracked, feet=np.moveaxis(lowest, 1, 0), feet_rows=rows.T), points

    def propagate(self, p, rng):
        """One frame of the prior: new :class:`Particles`, caches filled (see :meth:`init`)."""
        nz = self.noise
        n = p.root.shape[0]
        a = np.sqrt(1.0 - nz.coeff_step**2)
        coeffs = a * p.coeffs + nz.coeff_step * self.sigma * rng.standard_normal(p.coeffs.shape)
        phase = (p.phase + p.speed + nz.phase_step * rng.standard_normal(n)) % 1.0
        speed = p.speed + nz.speed_reversion * (self.speed0 - p.speed) + nz.speed_step * rng.standard_normal(n)
        rotation = small_rotations(rng, n, nz.rotation_step) @ p.rotation
        if self.tilt_table is not None:
            rotation = follow_tilt(rotation, p.phase, phase, self.tilt_table, self.tilt_rate)
        # The root is still p's: with foot contact the new root depends on the new feet, which do not depend on it.
        new, after = self._cached_points(Particles(root=p.root, rotation=rotation, coeffs=coeffs, phase=phase,
                                                   speed=speed))
        scale = None
        if self.scaled:
            scale = p.scale * (1.0 + nz.scale_step * rng.standard_normal(n))
        if self.contact is None:
            root = p.root + nz.root_step * rng.standard_normal((n, 3))
            return replace(new, root=root, scale=scale)
        before = self.candidates(p)
        step = self.contact.displacement_from(before, after, new.rotation)
        if scale is not None:
            step = step * scale[:, None]      # a bigger body's stance foot carries it farther
        root = p.root + step + nz.gait_root_step * rng.standard_normal((n, 3))
        if not self.flight:
            return replace(new, root=root, scale=scale)
        # the flight phase: the root heights that put the lowest foot on the floor, before and now
        size = np.ones(n) if scale is None else scale
        before_low, after_low = self.contact.lowest_candidate(before[1]), self.contact.lowest(after)
        if self.compiled_flight is not None:
            airborne, height, velocity = np.empty(n, bool), np.empty(n), np.empty((n, 3))
            fall = GRAVITY / float(self.fps) ** 2
            self.compiled_flight(np.ascontiguousarray(p.airborne), np.ascontiguousarray(p.root[:, 1]),
                                 np.ascontiguousarray(p.velocity), np.ascontiguousarray(size), self.floor,
                                 before_low, after_low, np.ascontiguousarray(step), float(self.fps), fall,
                                 TAKE_OFF_G * fall, TAKE_OFF_SPEED, SPEED_BLEND, self.VELOCITY_BLEND,
                                 airborne, height, velocity)
        else:
            stance0 = self.floor - size * before_low
            stance1 = self.floor - size * after_low
            known = np.nan_to_num(p.velocity)
            airborne, height, vy = flight_step(p.airborne, p.root[:, 1], known[:, 1], stance0, stance1, self.fps)
            velocity = p.velocity.copy()
            ground = ~airborne
            b = self.VELOCITY_BLEND
            velocity[ground] = np.where(np.isnan(p.velocity[ground]), step[ground],
                                        (1.0 - b) * p.velocity[ground] + b * step[ground])
            velocity[:, 1] = vy
        # in the air: the kept horizontal velocity and the ballistic height (no foot to plant)
        air = airborne
        drift = nz.gait_root_step * rng.standard_normal((int(air.sum()), 3))
        known = np.nan_to_num(p.velocity[air])
        root[air] = p.root[air] + np.column_stack([known[:, 0], np.zeros(air.sum()), known[:, 2]]) + drift
        root[air, 1] = height[air] + drift[:, 1]
        return replace(new, root=root, scale=scale, velocity=velocity, airborne=airborne)

    def planted(self, p0, p1):
        """Root displacement from particles ``p0`` to ``p1`` that keeps the stance foot in place.

        Parameters
        ----------
        p0, p1 : Particles
            The same N particles at frames t - 1 and t (only their poses and rotations count).

        Returns
        -------
        ndarray, shape (N, 3)
        """
        return self.contact.displacement_from(self.candidates(p0), self.feet(p1), p1.rotation)

    def feet(self, p):
        """:meth:`FootContact.points` of each particle (computed), shape (2 S, 3, N)."""
        return self.contact.points(self.angles(p), p.rotation)

    def candidates(self, p):
        """:meth:`FootContact.candidates` of each particle (cached or computed): rows (2, N), samples (2, N, 3)."""
        if p.feet is not None:
            return p.feet_rows.T, np.moveaxis(p.feet, 0, 1)
        return self.contact.candidates(self.feet(p))

    def angles(self, p):
        """Tracked-channel angles of each particle (cached or computed), shape (N, m_s), float32."""
        return p.tracked if p.tracked is not None else self.angles_of(p.phase, p.coeffs)

    def estimate(self, p, w):
        """Posterior mean state (circular mean for the phase).

        Parameters
        ----------
        p : Particles
        w : ndarray, shape (N,)
            Normalised weights.

        Returns
        -------
        dict
            ``coeffs`` (q,), ``phase``, ``speed``, ``root`` (3,), ``rotation`` (3, 3),
            ``scale`` and ``scale_spread`` (weighted sd; 1 and 0 without the scale).
        """
        z = (w * np.exp(2j * np.pi * p.phase)).sum()
        est = {"coeffs": w @ p.coeffs, "phase": float(np.angle(z) / (2 * np.pi) % 1.0),
               "speed": float(w @ p.speed), "root": w @ p.root, "rotation": mean_rotation(p.rotation, w),
               "scale": 1.0, "scale_spread": 0.0}
        if p.scale is not None:
            est["scale"] = float(w @ p.scale)
            est["scale_spread"] = float(np.sqrt(max(w @ (p.scale - est["scale"]) ** 2, 0.0)))
        return est


class AngleDynamics:
    """The no-model baseline: a random walk on the tracked joint angles.

    Parameters
    ----------
    model : CyclicMotionModel
        Used only to turn the initial state into angles and to set the steps.
    angles : callable
        As for :class:`ModelDynamics`, evaluating the model (initialisation only).
    channel_index : sequence of int
        Model channel index of each tracked channel.
    fps : float
    noise : NoiseLevels
    """

    def __init__(self, model, angles, channel_index, fps, noise):
        self.angles_of = angles
        self.noise = noise
        self.sigma = np.asarray(model.sigma_, dtype=np.float64)
        idx = list(channel_index)
        grid = np.arange(64) / 64.0
        velocity = model.evaluate(grid, deriv=1)[:, idx] * mean_speed(model, fps)
        self.steps = np.sqrt((velocity**2).mean(axis=0))

    def init(self, start, n, rng):
        """n particles: the model's initial cloud (as :class:`ModelDynamics` draws it) as angles."""
        nz = self.noise
        sigma = self.sigma
        coeffs = start.coeffs + nz.init_coeff * sigma * rng.standard_normal((n, sigma.size))
        phase = (start.phase + nz.init_phase * rng.standard_normal(n)) % 1.0
        return Particles(root=start.root + nz.init_root * rng.standard_normal((n, 3)),
                         rotation=small_rotations(rng, n, nz.init_rotation) @ start.rotation,
                         angles=self.angles_of(phase, coeffs).astype(np.float64))

    def adopt(self, p):
        """Particles made elsewhere as an initial cloud (they must hold ``angles``)."""
        return p

    def first_poses(self, start):
        """The initial state's poses at frames 0 and 1 (the model's, root at rest): see :meth:`ModelDynamics.first_poses`."""
        return [(self.angles_of(np.array([start.phase + k * start.speed]), start.coeffs[None]), start.root[None],
                 start.rotation[None], None) for k in (0, 1)]

    def propagate(self, p, rng):
        """One frame: every angle, the root and its rotation take a Gaussian step."""
        nz = self.noise
        n = p.root.shape[0]
        return Particles(root=p.root + nz.root_step * rng.standard_normal((n, 3)),
                         rotation=small_rotations(rng, n, nz.rotation_step) @ p.rotation,
                         angles=p.angles + self.steps * rng.standard_normal(p.angles.shape))

    def angles(self, p):
        """Tracked-channel angles, shape (N, m_s)."""
        return p.angles

    def estimate(self, p, w):
        """Posterior mean: ``angles`` (m_s,), ``root`` (3,), ``rotation`` (3, 3)."""
        return {"angles": w @ p.angles, "root": w @ p.root, "rotation": mean_rotation(p.rotation, w)}


def mean_rotation(R, w):
    """Weighted mean of rotations projected back onto SO(3), shape (3, 3)."""
    M = np.einsum("n,nij->ij", w, R)
    U, _, Vt = np.linalg.svd(M)
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))])
    return U @ D @ Vt
