"""The cyclic motion model theta(psi; c) = mu(psi) + sum_k c_k v_k(psi) (paper eq. 2).

:class:`CyclicMotionModel` follows scikit-learn's contract: ``__init__`` only
stores parameters, :meth:`~CyclicMotionModel.fit` validates the training
sequences, runs period estimation, alignment and functional PCA, sets the
trailing-underscore attributes and returns ``self``. Curves are held as
Fourier coefficients (:mod:`.fourier`) and evaluated at any real phase; the
prior is ``c ~ N(0, diag(sigma**2))`` from the per-cycle scores.
"""

import io
import json
import os

import numpy as np
from scipy.optimize import minimize_scalar

from . import fourier
from .alignment import PHASE_CHANNEL, PHASE_EXTREMUM, align, best_offset
from .atomic import atomic_write
from .errors import ModelError, SequenceError
from .fpca import dissect, fpca
from .gap_fill import regression_fill, sharpen
from .joint_period import estimate_periods
from .period import estimate_period
from .root_travel import mean_tilt, tilt_curve
from .sequence import MotionSequence

#: Version of the saved form (NPZ keys and ``to_dict``); bumped on incompatible change.
SCHEMA_VERSION = 1
#: Identifies the basis the coefficients refer to.
BASIS = "orthonormal-real-fourier:1,sqrt2cos,sqrt2sin"
#: Fourier coefficients per channel of a projected sequence's own style curve.
STYLE_FOURIER = 9
#: Projections of :meth:`CyclicMotionModel.fill`, each seeing the previous fill (see there).
FILL_ROUNDS = 3
#: Rounds of the in-sequence regression that ends :meth:`CyclicMotionModel.fill`, each after a projection.
FILL_REGRESSION_ROUNDS = 3
#: Cycles with at least this observed fraction define the prior sigma.
PRIOR_MIN_OBSERVED = 0.5

_PARAMS = ("n_components", "n_fourier", "n_samples", "variance_target", "max_components", "min_period",
           "max_period", "tol", "max_iter", "align_tol", "n_knots", "phase_channel", "phase_extremum",
           "max_gap", "min_cycle_observed")


def check_sequences(sequences):
    """Validate training sequences and bring them to the first one's channel order.

    Parameters
    ----------
    sequences : list of MotionSequence

    Returns
    -------
    list of MotionSequence

    Raises
    ------
    SequenceError
        Empty list, mismatched channel sets (naming files and channels), a
        channel without any valid value in every sequence.
    """
    sequences = list(sequences)
    if not sequences:
        raise SequenceError("no training sequences given")
    for s in sequences:
        if not isinstance(s, MotionSequence):
            raise SequenceError(f"expected MotionSequence, got {type(s).__name__}")
    first = sequences[0]
    ref = set(first.channels)
    out = [first]
    for s in sequences[1:]:
        have = set(s.channels)
        if have != ref:
            extra, lacking = sorted(have - ref), sorted(ref - have)
            raise SequenceError(
                f"{s.source or 'sequence'}: channels differ from {first.source or 'the first sequence'}"
                + (f"; lacks {lacking[:5]}" if lacking else "")
                + (f"; has extra {extra[:5]}" if extra else "")
            )
        out.append(s if s.channels == first.channels else s.select(first.channels))
    observed = np.zeros(len(first.channels), dtype=bool)
    for s in out:
        observed |= (~np.isnan(s.angles)).any(axis=0)
    if not observed.all():
        bad = [first.channels[i] for i in np.flatnonzero(~observed)]
        raise SequenceError(f"channel {bad[0]} has no valid value in any training sequence"
                            + (f" (nor {bad[1:5]})" if len(bad) > 1 else ""))
    return out


def _root_stats(seq, period):
    """Forward displacement per cycle (m) and median root height, NaN if unknown."""
    rp = seq.root_position
    if rp is None or np.isnan(rp).all():
        return np.nan, np.nan
    ok = ~np.isnan(rp).any(axis=1)
    idx = np.flatnonzero(ok)
    if idx.size < 2:
        return np.nan, np.nan
    # Y is up in BVH: horizontal travel is in the X-Z plane
    travel = np.hypot(*(rp[idx[-1], [0, 2]] - rp[idx[0], [0, 2]]))
    cycles = (idx[-1] - idx[0]) / period
    return float(travel / cycles), float(np.median(rp[idx, 1]))


class CyclicMotionModel:
    """Eigen-model of cyclic motion learnt from motion capture.

    Parameters
    ----------
    n_components : int, optional
        Rank q; default the smallest explaining ``variance_target``, capped at
        ``max_components``.
    n_fourier : int
        Fourier coefficients per angle (the paper's 20).
    n_samples : int
        Reference samples per cycle T (default 64).
    variance_target, max_components : float, int
        Rule for the default q.
    min_period, max_period : float, optional
        Period search range in frames of each sequence; default 50-250 frames
        at 120 fps, scaled by the sequence's fps.
    tol : float
        FPCA stopping rule (relative residual improvement).
    max_iter : int
        FPCA iteration cap.
    align_tol : float
        Alignment stopping rule (relative error improvement).
    n_knots : int
        Knots of the periodic reference spline.
    phase_channel : str
        Channel whose extremum defines phase 0 (falls back to the channel of
        largest range when absent).
    phase_extremum : {"min", "max"}
        Default "min" of ``LeftUpLeg:Xrotation``: maximum left hip flexion.
    max_gap : float
        Longest gap (seconds) the per-cycle functional estimate bridges by
        interpolation; longer gaps are imputed by the FPCA.
    min_cycle_observed : float
        Cycles of the dissection (step 1) with a smaller observed fraction
        (the slivers at the ends of a sequence) are left out of the design matrix.

    Attributes
    ----------
    channels_ : tuple of str, length m
    n_components_ : int
        q.
    mean_coef_ : ndarray, shape (m, n_fourier)
        Fourier coefficients of mu.
    components_coef_ : ndarray, shape (q, m, n_fourier)
        Of v_k, orthonormal in L2 summed over angles.
    sigma_ : ndarray, shape (q,)
        Prior standard deviations of c.
    singular_values_, explained_variance_ratio_ : ndarray, shape (q,)
    noise_variance_ : float
        Mean squared residual per observed design entry (MAP projection).
    periods_, offsets_, fps_ : ndarray, shape (n,)
        Per training sequence, in its frames.
    sources_ : tuple of str
    n_cycles_ : ndarray of int, shape (n,)
        Cycles of each sequence in the design matrix.
    missing_fraction_ : ndarray, shape (n,)
    n_iter_, converged_ : int, bool
        Of the functional PCA.
    period_seconds_, stride_length_, root_height_ : float
        Mean cadence, forward root travel per cycle (m), root height (m); NaN if unknown.
    root_tilt_ : ndarray, shape (3, 3)
        The training walks' mean root orientation without its heading (the
        pelvis's pitch and roll, :func:`~.root_travel.mean_tilt`); the
        synthesised root keeps it when the model has no curve. Identity for
        models saved without it.
    root_tilt_curve_ : ndarray, shape (B, 3, 3) or None
        The same per phase bin (:func:`~.root_travel.tilt_curve`): the pelvis
        rocks by about 5 degrees each way once a cycle. The tracker's prior
        pulls the root's tilt towards it, and the synthesised root rocks with
        it (:func:`~.root_travel.model_tilt`). None for models saved without it.
    skeleton_ : Skeleton or None
        Of the first training sequence.
    stn_curves_ : list of StnCurve or None
        Not saved.
    period_methods_ : tuple of str
        How each period was found (``"eq1"``, ``"eq1-short-joint"`` for a
        clip of fewer than two cycles, ``"given"``); not saved.
    alignment_ : AlignmentResult
        Not saved.
    fpca_ : FPCAResult
        With the imputed design matrix; not saved.
    """

    def __init__(self, n_components=None, n_fourier=20, n_samples=64, variance_target=0.9, max_components=10,
                 min_period=None, max_period=None, tol=1e-6, max_iter=2000, align_tol=1e-6, n_knots=24,
                 phase_channel=PHASE_CHANNEL, phase_extremum=PHASE_EXTREMUM, max_gap=0.025,
                 min_cycle_observed=0.25):
        self.n_components = n_components
        self.n_fourier = n_fourier
        self.n_samples = n_samples
        self.variance_target = variance_target
        self.max_components = max_components
        self.min_period = min_period
        self.max_period = max_period
        self.tol = tol
        self.max_iter = max_iter
        self.align_tol = align_tol
        self.n_knots = n_knots
        self.phase_channel = phase_channel
        self.phase_extremum = phase_extremum
        self.max_gap = max_gap
        self.min_cycle_observed = min_cycle_observed

    def get_params(self):
        """dict: the constructor parameters."""
        return {k: getattr(self, k) for k in _PARAMS}

    # ------------------------------------------------------------------ fit
    def fit(self, sequences, periods=None, estimates=None):
        """Learn the model from training sequences.

        Parameters
        ----------
        sequences : list of MotionSequence
            Same channel set (any order); NaN = missing.
        periods : array_like, optional
            Known periods in frames (skips the period search).
        estimates : list of PeriodEstimate, optional
            The period search already done, one per sequence (a batch that
            refuses the files it cannot use does it first); their periods
            and curves are used.

        Returns
        -------
        self
        """
        for _ in self.iter_fit(sequences, periods, estimates):
            pass
        return self

    def iter_fit(self, sequences, periods=None, estimates=None):
        """:meth:`fit` as a generator of progress, for a UI that must stay responsive.

        Yields
        ------
        fraction : float
            Work done, 0 to 1 (the last item is 1.0 and the model is fitted).
        message : str
        """
        fourier.check_resolution(self.n_fourier, self.n_samples)
        if self.phase_extremum not in ("min", "max"):
            raise ModelError(f"phase_extremum must be 'min' or 'max', got {self.phase_extremum!r}")
        seqs = check_sequences(sequences)
        channels = seqs[0].channels
        names = [s.source or f"sequence {i}" for i, s in enumerate(seqs)]
        if estimates is not None:
            if len(estimates) != len(seqs):
                raise SequenceError(f"{len(estimates)} period estimates for {len(seqs)} sequences")
            self.stn_curves_ = [e.curve for e in estimates]
            self.period_methods_ = tuple(getattr(e, "method", "eq1") for e in estimates)
            periods = np.array([e.period for e in estimates])
        elif periods is None:
            yield 0.0, f"cycle lengths of {len(seqs)} sequences"
            # short takes (1.15-2 cycles) are read with the joint curve of all
            # the clips; a clip below the limit raises ShortSequenceError naming it
            est = estimate_periods([(s.angles, s.fps, name, channels) for s, name in zip(seqs, names)],
                                   self.min_period, self.max_period)
            self.stn_curves_ = [e.curve for e in est]
            self.period_methods_ = tuple(e.method for e in est)
            periods = np.array([e.period for e in est])
        else:
            periods = np.asarray(periods, dtype=np.float64)
            self.stn_curves_ = None
            self.period_methods_ = ("given",) * len(seqs)
            if periods.shape != (len(seqs),) or not np.all(periods >= 2):
                raise SequenceError(f"periods must be {len(seqs)} values of at least 2 frames, got {periods}")
        phase = _canonical_channel(self.phase_channel, channels, seqs[0].skeleton)
        phase_index = channels.index(phase) if phase in channels else None
        yield 0.4, "aligning the sequences"
        self.alignment_ = align([s.angles for s in seqs], periods, self.n_knots, self.align_tol,
                                phase_channel=phase_index, extremum=self.phase_extremum)
        blocks, counts = [], []
        for s, p, o in zip(seqs, periods, self.alignment_.offsets):
            cycles = dissect(s.angles, p, o, self.n_samples, max_gap=int(round(self.max_gap * s.fps)))
            # end cycles that barely overlap the data carry little information
            # and make the imputation converge at the rate of their missing share
            keep = (~np.isnan(cycles)).mean(axis=(1, 2)) >= self.min_cycle_observed
            blocks.append(cycles[keep])
            counts.append(int(keep.sum()))
        design = np.concatenate(blocks)
        empty = ~(~np.isnan(design)).any(axis=(0, 2))
        if empty.any():
            raise SequenceError(f"channel {channels[int(np.flatnonzero(empty)[0])]} has no valid value in the "
                                "cycles kept for learning")
        yield 0.7, "functional PCA"
        self.fpca_ = res = fpca(design, self.n_components, self.n_fourier, self.tol, self.max_iter,
                                self.variance_target, self.max_components)
        self.channels_ = tuple(channels)
        self.n_components_ = res.components_coef.shape[0]
        self.mean_coef_ = res.mean_coef
        self.components_coef_ = res.components_coef
        self.singular_values_ = res.singular_values
        self.explained_variance_ratio_ = res.explained_variance_ratio
        frac = res.observed.mean(axis=(1, 2))
        good = frac >= PRIOR_MIN_OBSERVED
        scores = res.scores[good] if good.sum() >= 2 else res.scores
        self.sigma_ = np.maximum(scores.std(axis=0, ddof=1), 1e-12)
        resid = np.where(res.observed, res.design - self._grid_reconstruction(res), 0.0)
        # floored so that the MAP projection stays regular on noise-free data
        self.noise_variance_ = max(float((resid**2).sum() / max(res.observed.sum(), 1)), 1e-12)
        self.n_iter_, self.converged_ = res.n_iter, res.converged
        self.periods_ = periods
        self.offsets_ = self.alignment_.offsets
        self.fps_ = np.array([s.fps for s in seqs])
        self.sources_ = tuple(names)
        self.n_cycles_ = np.array(counts)
        self.missing_fraction_ = np.array([s.missing_fraction() for s in seqs])
        self.period_seconds_ = float(np.mean(periods / self.fps_))
        stats = np.array([_root_stats(s, p) for s, p in zip(seqs, periods)])
        self.stride_length_ = float(np.nanmean(stats[:, 0])) if np.isfinite(stats[:, 0]).any() else float("nan")
        self.root_height_ = float(np.nanmean(stats[:, 1])) if np.isfinite(stats[:, 1]).any() else float("nan")
        self.rotation_order_ = seqs[0].rotation_order
        self.skeleton_ = seqs[0].skeleton
        self.root_tilt_ = mean_tilt(seqs)
        self.root_tilt_curve_ = tilt_curve(seqs, self.periods_, self.offsets_)
        yield 1.0, f"learnt {self.n_components_} components from {int(self.n_cycles_.sum())} cycles"

    @staticmethod
    def _grid_reconstruction(res):
        n_samples = res.design.shape[2]
        s = fourier.synthesis_matrix(n_samples, res.mean_coef.shape[1])
        low = np.einsum("nq,qmf->nmf", res.scores, res.components_coef) + res.mean_coef
        return low @ s

    def _check_fitted(self):
        if not hasattr(self, "mean_coef_"):
            raise ModelError("the model is not fitted (call fit or load a model file)")

    # ------------------------------------------------------------ evaluate
    def evaluate(self, phase, coeffs=None, deriv=0):
        """Angles theta(psi; c) at arbitrary phases.

        Parameters
        ----------
        phase : array_like, shape (P,)
            Phases (period 1; any real value).
        coeffs : array_like, shape (q,) or (P, q), optional
            Component coefficients (radians-scale, not sigma units); zero by default.
        deriv : int
            Phase-derivative order (0, 1, 2).

        Returns
        -------
        ndarray, shape (P, m)
        """
        self._check_fitted()
        phase = np.asarray(phase, dtype=np.float64).ravel()
        b = fourier.basis(phase, self.mean_coef_.shape[1], deriv)
        out = b @ self.mean_coef_.T
        if coeffs is not None:
            c = np.asarray(coeffs, dtype=np.float64)
            if c.shape[-1] != self.n_components_:
                raise ModelError(f"expected {self.n_components_} coefficients, got {c.shape[-1]}")
            comp = np.einsum("qmf,pf->pqm", self.components_coef_, b)
            out = out + (np.einsum("pq,pqm->pm", np.broadcast_to(c, (phase.size, c.shape[-1])), comp))
        return out

    def sample(self, n, seed=None):
        """Draw ``n`` coefficient vectors from the prior N(0, diag(sigma**2)).

        Parameters
        ----------
        n : int
        seed : int or numpy.random.Generator, optional

        Returns
        -------
        ndarray, shape (n, q)
        """
        self._check_fitted()
        rng = np.random.default_rng(seed)
        return rng.standard_normal((n, self.n_components_)) * self.sigma_

    def synthesize(self, coeffs=None, n_cycles=4, fps=None, speed=1.0, start_phase=0.0):
        """Synthesise a walk.

        Parameters
        ----------
        coeffs : array_like, shape (k,), optional
            Coefficients in sigma units for the first k <= q components (rest 0).
        n_cycles : float
            Number of cycles.
        fps : float, optional
            Frames per second; default the first training sequence's.
        speed : float
            Cadence multiplier (cycles per second relative to the training mean).
        start_phase : float

        Returns
        -------
        MotionSequence
            With the training skeleton (if any) and a root that moves as the
            planted foot carries it (:meth:`root_path`).
        """
        self._check_fitted()
        c = np.zeros(self.n_components_)
        if coeffs is not None:
            given = np.asarray(coeffs, dtype=np.float64).ravel()
            if given.size > self.n_components_:
                raise ModelError(f"{given.size} coefficients given; the model has {self.n_components_} components")
            if not np.all(np.isfinite(given)):
                raise ModelError("coefficients must be finite")
            c[: given.size] = given
        if not (np.isfinite(speed) and speed > 0):
            raise ModelError(f"speed must be positive, got {speed}")
        if not (np.isfinite(n_cycles) and n_cycles > 0):
            raise ModelError(f"number of cycles must be positive, got {n_cycles}")
        fps = float(self.fps_[0] if fps is None else fps)
        if not (np.isfinite(fps) and fps > 0):
            raise ModelError(f"fps must be positive, got {fps}")
        period = self.period_seconds_ * fps / speed
        n_frames = max(2, int(round(n_cycles * period)))
        phase = start_phase + np.arange(n_frames) / period
        angles = self.evaluate(phase, c * self.sigma_)
        root, rotation = self.root_path(c * self.sigma_, phase - start_phase, start_phase)
        return MotionSequence(angles, self.channels_, fps, root_position=root, root_rotation=rotation,
                              rotation_order=self.rotation_order_, skeleton=self.skeleton_, source="synth",
                              notes=[f"synthesised: coefficients {c.tolist()} sigma, {n_cycles} cycles, speed {speed}"])

    def root_path(self, coeffs, phase, start_phase=0.0):
        """Root positions and rotations of the walk ``coeffs`` at phases after ``start_phase``.

        From the planted foot (:mod:`.root_travel`, the tracker's foot contact)
        on the training skeleton: the horizontal travel keeps the stance foot
        in place, the height puts the feet's lowest point on the floor, and the
        root, tilted as the training walks' pelvis at each phase
        (``root_tilt_curve_``; a model saved before the curve: their constant
        ``root_tilt_``), is turned about the vertical so that the walker faces
        where it goes (:meth:`~.root_travel.CycleTravel.heading`). Without a skeleton,
        the learnt stride along +Z at the learnt root height (the feet then
        slide wherever the sliders change the stride).

        Parameters
        ----------
        coeffs : ndarray, shape (q,)
            Component coefficients (not sigma units).
        phase : array_like, shape (P,)
            Phase elapsed since ``start_phase`` (cycles).
        start_phase : float

        Returns
        -------
        position : ndarray, shape (P, 3)
            File axes (Y up): X and Z zero at phase 0, Y the root's height.
        rotation : ndarray, shape (P, 3)
            Root Euler angles in ``rotation_order_``: the tilt at each phase turned to the heading.
        """
        from .foot_contact import forward_direction
        from .rotations import axis_rotation, matrix_to_euler
        from .root_travel import model_tilt, model_travel

        phase = np.asarray(phase, dtype=np.float64).ravel()
        position, rotation = np.zeros((phase.size, 3)), np.zeros((phase.size, 3))
        if self.skeleton_ is None:
            if np.isfinite(self.root_height_):
                position[:, 1] = self.root_height_
            if np.isfinite(self.stride_length_):
                position[:, 2] = phase * self.stride_length_
            return position, rotation
        travel = model_travel(self, coeffs)
        yaw = travel.heading(forward_direction(self.skeleton_))
        # the whole body turns, so its travel turns with it (the contact rule is rotation invariant)
        position = (travel.at(start_phase + phase) - travel.at([start_phase])) @ axis_rotation("Y", yaw).T
        position[:, 1] = travel.height_at(start_phase + phase)
        # unwrapped along the phase, so that keys interpolate the rock and never a turn through 2 pi
        rotation[:] = np.unwrap(matrix_to_euler(axis_rotation("Y", yaw) @ model_tilt(self, start_phase + phase),
                                                self.rotation_order_), axis=0)
        return position, rotation

    # ------------------------------------------------------------- project
    def _select(self, sequence):
        missing = [c for c in self.channels_ if c not in sequence.channels]
        if missing:
            raise ModelError(f"{sequence.source or 'sequence'}: lacks model channels {missing[:5]}"
                             + (f" and {len(missing) - 5} more" if len(missing) > 5 else ""))
        return sequence.select(self.channels_).angles

    def _map_coefficients(self, resid, design, valid):
        """MAP coefficients per group: (sum V V'/s2 + diag(1/sigma2)) c = sum V r / s2."""
        gram = np.einsum("tqa,tpa->qp", design * valid[:, None, :], design)
        rhs = np.einsum("tqa,ta->q", design, np.where(valid, resid, 0.0))
        lam = self.noise_variance_ / self.sigma_**2
        return np.linalg.solve(gram + np.diag(lam), rhs)

    def _component_values(self, phase):
        b = fourier.basis(phase, self.mean_coef_.shape[1])
        return b @ self.mean_coef_.T, np.einsum("qmf,tf->tqm", self.components_coef_, b)

    def project_pose(self, pose, n_phase=256):
        """Project one pose onto (c, psi).

        Parameters
        ----------
        pose : array_like, shape (m,)
            Angles in model channel order; NaN = unknown.
        n_phase : int
            Phase grid of the search, refined by a bounded Brent search
            within one grid step of the best point.

        Returns
        -------
        coeffs : ndarray, shape (q,)
        phase : float
        """
        self._check_fitted()
        pose = np.asarray(pose, dtype=np.float64)
        if pose.shape != (len(self.channels_),):
            raise ModelError(f"pose must have {len(self.channels_)} angles, got shape {pose.shape}")
        valid = ~np.isnan(pose)
        if not valid.any():
            raise ModelError("pose has no valid angle")
        def cost(psi):
            mu, comp = self._component_values(np.array([psi]))
            c = self._map_coefficients((pose - mu[0])[None], comp[0][None], valid[None])
            r = np.where(valid, pose - mu[0] - c @ comp[0], 0.0)
            return (r**2).sum() / self.noise_variance_ + ((c / self.sigma_) ** 2).sum(), c

        grid = np.arange(n_phase) / n_phase
        costs = [cost(psi)[0] for psi in grid]
        start = grid[int(np.argmin(costs))]
        res = minimize_scalar(lambda psi: cost(psi)[0], bounds=(start - 1.0 / n_phase, start + 1.0 / n_phase),
                              method="bounded", options={"xatol": 1e-6})
        psi = float(res.x) if res.fun < min(costs) else float(start)
        return cost(psi)[1], psi % 1.0

    def project(self, sequence):
        """Project a sequence onto per-cycle coefficients and per-frame phase.

        Parameters
        ----------
        sequence : MotionSequence
            Must hold the model channels; NaN = missing.

        Returns
        -------
        dict
            ``period`` (frames), ``offset`` (frame of phase 0), ``phase`` (T,),
            ``cycle_coeffs`` (K, q), ``coeffs`` (T, q) interpolated between
            cycle centres, ``style`` (T, m) this sequence's own periodic
            deviation from the model (``STYLE_FOURIER`` coefficients per
            channel, fitted to its observed frames), ``period_estimated`` (bool).
        """
        self._check_fitted()
        z = self._select(sequence)
        name = sequence.source or "sequence"
        n_frames = z.shape[0]
        try:
            period = estimate_period(z, sequence.fps, self.min_period, self.max_period, name=name).period
            estimated = True
        except SequenceError:
            # too short or too gappy for its own period: the model's cadence is the best guess
            period, estimated = self.period_seconds_ * sequence.fps, False
        valid = ~np.isnan(z)
        if not valid.any():
            raise SequenceError(f"{name}: no valid value in the model channels")
        offset, _ = best_offset(np.where(valid, z, 0.0), valid.astype(float), period, lambda ph: self.evaluate(ph))
        phase = np.mod((np.arange(n_frames) - offset) / period, 1.0)
        cycle = np.floor((np.arange(n_frames) - offset) / period).astype(np.int64)
        mu, comp = self._component_values(phase)
        ids = np.unique(cycle)
        centres = offset + (ids + 0.5) * period
        bias = np.zeros(z.shape)
        # A new subject differs from the training subjects by a style of its
        # own (marker placement, gait): a low-order periodic curve per channel,
        # fitted to the observed frames, alternating with the per-cycle MAP fit.
        style = fourier.basis(phase, STYLE_FOURIER)
        for _ in range(3):
            resid = z - mu - bias
            coeffs = np.array([self._map_coefficients(resid[cycle == k], comp[cycle == k], valid[cycle == k])
                               for k in ids])
            per_frame = np.column_stack([np.interp(np.arange(n_frames), centres, coeffs[:, j])
                                         for j in range(self.n_components_)])
            bias = _style_curves(z - mu - np.einsum("tq,tqm->tm", per_frame, comp), valid, style)
        return {"period": float(period), "offset": float(offset), "phase": phase, "cycle_coeffs": coeffs,
                "coeffs": per_frame, "style": bias, "period_estimated": estimated}

    def _projected(self, proj):
        """The prediction (T, m) of a :meth:`project` result: theta(psi_t; c_t) plus the style curve."""
        mu, comp = self._component_values(proj["phase"])
        return mu + np.einsum("tq,tqm->tm", proj["coeffs"], comp) + proj["style"]

    def fill(self, sequence, blend=True, rounds=FILL_ROUNDS):
        """Fill the missing values of the model channels of a sequence.

        Each frame gets ``theta(psi_t; c_t)`` plus the sequence's own style
        curve from :meth:`project`. With ``blend`` that prediction is
        sharpened by the sequence's observed frames (:mod:`.gap_fill`): the
        residual's conditional mean given the channels observed at the same
        frame, and what is left carried into each gap from its two bordering
        observed frames, so a fill meets the data without a jump. The fill
        is then projected again and re-sharpened, ``rounds`` times in all
        (each projection sees the previous fill where data are missing, the
        way the FPCA's own imputation alternates). Last, a regression of each
        gapped channel on the others, learnt from this sequence's own frames,
        replaces the fill inside the gaps, its error at each gap's bordering
        frames carried in so it meets the data (:func:`.gap_fill.regression_fill`).

        Parameters
        ----------
        sequence : MotionSequence
        blend : bool
        rounds : int
            Projections (at least 1).

        Returns
        -------
        MotionSequence
            A copy; observed values are unchanged.
        """
        z = self._select(sequence)
        missing = np.isnan(z)
        out = sequence.copy()
        index = {c: i for i, c in enumerate(sequence.channels)}
        cols = [index[c] for c in self.channels_]
        current = sequence
        for _ in range(max(1, int(rounds))):
            proj = self.project(current)
            pred = self._projected(proj)
            if blend:
                pred = sharpen(z, pred, proj["period"])
            out.angles[:, cols] = np.where(missing, pred, z)
            current = out
        # the in-sequence regression learns from a complete estimate, so it comes last; each
        # further round sees the other gapped channels (its regressors) filled by the one before
        for _ in range(FILL_REGRESSION_ROUNDS if blend and missing.any() else 0):
            proj = self.project(out)
            out.angles[:, cols] = regression_fill(z, out.angles[:, cols], self._projected(proj), proj["phase"],
                                                  proj["period"])
        n = int(missing.sum())
        out.notes = list(sequence.notes) + [f"filled {n} missing values from the cyclic motion model"]
        return out

    # ---------------------------------------------------------- save/load
    def to_dict(self):
        """Plain-Python form (lists, floats, strings) for Blender custom properties.

        Returns
        -------
        dict
        """
        self._check_fitted()
        d = {
            "schema_version": SCHEMA_VERSION,
            "kind": "cyclic_motion.CyclicMotionModel",
            "basis": BASIS,
            "channels": list(self.channels_),
            "n_samples": int(self.n_samples),
            "n_fourier": int(self.mean_coef_.shape[1]),
            "n_components": int(self.n_components_),
            "mean": self.mean_coef_.tolist(),
            "components": self.components_coef_.tolist(),
            "sigma": self.sigma_.tolist(),
            "singular_values": self.singular_values_.tolist(),
            "explained_variance_ratio": self.explained_variance_ratio_.tolist(),
            "noise_variance": float(self.noise_variance_),
            "periods": self.periods_.tolist(),
            "offsets": self.offsets_.tolist(),
            "fps": self.fps_.tolist(),
            "sources": list(self.sources_),
            "n_cycles": self.n_cycles_.tolist(),
            "missing_fraction": self.missing_fraction_.tolist(),
            "n_iter": int(self.n_iter_),
            "converged": bool(self.converged_),
            "period_seconds": float(self.period_seconds_),
            "stride_length": float(self.stride_length_),
            "root_height": float(self.root_height_),
            "rotation_order": str(self.rotation_order_),
            "root_tilt": self.root_tilt_.tolist(),
            "params": json.dumps(self.get_params()),
        }
        if getattr(self, "root_tilt_curve_", None) is not None:
            d["root_tilt_curve"] = self.root_tilt_curve_.tolist()
        if self.skeleton_ is not None:
            d["skeleton"] = {k: np.asarray(v).tolist() for k, v in self.skeleton_.to_arrays(prefix="").items()}
        return d

    @classmethod
    def from_dict(cls, d):
        """Inverse of :meth:`to_dict` (also accepts the arrays of a model NPZ).

        Raises
        ------
        ModelError
            Unknown schema version, missing keys or inconsistent shapes.
        """
        try:
            version = int(np.asarray(d["schema_version"]))
        except (KeyError, TypeError, ValueError):
            raise ModelError("not a cyclic motion model (no schema_version)") from None
        if version != SCHEMA_VERSION:
            raise ModelError(f"model schema version {version} is not supported (this version reads {SCHEMA_VERSION})")
        try:
            params = json.loads(str(np.asarray(d["params"])))
            model = cls(**{k: v for k, v in params.items() if k in _PARAMS})
            model.channels_ = tuple(str(c) for c in np.asarray(d["channels"]).tolist())
            model.mean_coef_ = np.asarray(d["mean"], dtype=np.float64)
            model.components_coef_ = np.asarray(d["components"], dtype=np.float64)
            model.sigma_ = np.asarray(d["sigma"], dtype=np.float64)
            model.singular_values_ = np.asarray(d["singular_values"], dtype=np.float64)
            model.explained_variance_ratio_ = np.asarray(d["explained_variance_ratio"], dtype=np.float64)
            model.noise_variance_ = float(np.asarray(d["noise_variance"]))
            model.periods_ = np.asarray(d["periods"], dtype=np.float64)
            model.offsets_ = np.asarray(d["offsets"], dtype=np.float64)
            model.fps_ = np.asarray(d["fps"], dtype=np.float64)
            model.sources_ = tuple(str(s) for s in np.asarray(d["sources"]).tolist())
            model.n_cycles_ = np.asarray(d["n_cycles"], dtype=np.int64)
            model.missing_fraction_ = np.asarray(d["missing_fraction"], dtype=np.float64)
            model.n_iter_ = int(np.asarray(d["n_iter"]))
            model.converged_ = bool(np.asarray(d["converged"]))
            model.period_seconds_ = float(np.asarray(d["period_seconds"]))
            model.stride_length_ = float(np.asarray(d["stride_length"]))
            model.root_height_ = float(np.asarray(d["root_height"]))
            model.rotation_order_ = str(np.asarray(d["rotation_order"]))
            # models saved before the tilt was learnt stand the pelvis upright, as they did
            model.root_tilt_ = np.asarray(d["root_tilt"] if "root_tilt" in d else np.eye(3), dtype=np.float64)
            # models saved before the tilt curve was learnt: the tracker's prior leaves the tilt free,
            # and the eigen-walk keeps the constant tilt
            curve = d["root_tilt_curve"] if "root_tilt_curve" in d else None
            model.root_tilt_curve_ = None if curve is None else np.asarray(curve, dtype=np.float64)
        except (KeyError, TypeError, ValueError) as exc:
            raise ModelError(f"model data is incomplete or malformed ({exc.__class__.__name__}: {exc})") from None
        m, q = len(model.channels_), model.sigma_.size
        nf = model.mean_coef_.shape[-1] if model.mean_coef_.ndim == 2 else -1
        if (model.mean_coef_.shape != (m, nf) or model.components_coef_.shape != (q, m, nf)
                or model.singular_values_.shape != (q,) or model.fps_.shape != model.periods_.shape
                or model.root_tilt_.shape != (3, 3)
                or (model.root_tilt_curve_ is not None and (model.root_tilt_curve_.ndim != 3
                                                            or model.root_tilt_curve_.shape[1:] != (3, 3)))):
            raise ModelError("model arrays have inconsistent shapes")
        model.n_components_ = q
        model.n_fourier = nf
        model.skeleton_ = _skeleton_from(d)
        return model

    def save(self, path):
        """Write the model to ``path`` (.npz) atomically."""
        d = self.to_dict()
        arrays = {k: np.asarray(v) for k, v in d.items() if k != "skeleton"}
        if self.skeleton_ is not None:
            arrays.update(self.skeleton_.to_arrays(prefix="skeleton_"))
        buf = io.BytesIO()
        np.savez_compressed(buf, **arrays)
        with atomic_write(path, "wb") as fh:
            fh.write(buf.getvalue())

    @classmethod
    def load(cls, path):
        """Read a model written by :meth:`save`.

        Raises
        ------
        ModelError
            Not a model file, unsupported schema, malformed content.
        """
        from .npz_io import load_npz_arrays

        try:
            arrays = load_npz_arrays(path, what="model")
        except Exception as exc:  # MocapFormatError names the file; a model error is what callers expect
            raise ModelError(str(exc)) from None
        try:
            return cls.from_dict(arrays)
        except ModelError as exc:
            raise ModelError(f"{os.fspath(path)}: {exc}") from None


def _canonical_channel(channel, channels, skeleton):
    """``channel`` (canonical joint names) as the skeleton names it: ``LeftUpLeg:Xrotation`` is
    ``UpperLeg_L:Xrotation`` on an _L/_R skeleton (:func:`~cyclic_motion.core.joints.canonical_names`)."""
    if channel in channels or skeleton is None:
        return channel
    from .joints import canonical_names
    from .sequence import channel_name, split_channel

    bone, axis = split_channel(channel)
    names = canonical_names(skeleton)
    return channel_name(names[bone], axis) if bone in names else channel


def _skeleton_from(d):
    from .skeleton import Skeleton

    if "skeleton" in d:
        return Skeleton.from_arrays({k: np.asarray(v) for k, v in d["skeleton"].items()}, prefix="")
    return Skeleton.from_arrays(d, prefix="skeleton_")


def _style_curves(resid, valid, basis, ridge=1e-6):
    """Per-channel least-squares periodic curve through the valid residuals.

    Parameters
    ----------
    resid : ndarray, shape (T, m)
    valid : ndarray of bool, shape (T, m)
    basis : ndarray, shape (T, nb)
        Fourier basis at each frame's phase.

    Returns
    -------
    ndarray, shape (T, m)
        The fitted curves at every frame (a channel with fewer than ``3 nb``
        valid frames gets only its mean).
    """
    nb = basis.shape[1]
    w = valid.astype(np.float64)
    r = np.where(valid, resid, 0.0)
    gram = np.einsum("tm,tf,tg->mfg", w, basis, basis)
    rhs = np.einsum("tm,tf->mf", r, basis)
    enough = w.sum(axis=0) >= 3 * nb
    gram[~enough, 1:, :] = 0.0
    gram[~enough, :, 1:] = 0.0
    rhs[~enough, 1:] = 0.0
    scale = np.maximum(np.trace(gram, axis1=1, axis2=2), 1.0) * ridge
    coef = np.linalg.solve(gram + scale[:, None, None] * np.eye(nb), rhs[:, :, None])[:, :, 0]
    return basis @ coef.T
