"""The tracker's settings: one dataclass, the one source of their defaults.

The command line's ``track`` flags and the Blender Track operator's
properties are derived from the fields of :class:`TrackerOptions` that carry
a ``help`` text in their metadata (:func:`add_arguments`,
:func:`options_from_namespace`); the rest are for the Python API.
``result.npz`` records :meth:`TrackerOptions.as_dict` of the run.

What is not an option, and why (measured on the tuning clips, ``docs/TRACKING.md``):
a gait scale kappa in the state (cost 9 mm), a frame-0 appearance template
(no accuracy gain, 0.67x the speed), and a root carried by the model's
training stride along a heading instead of by the planted foot (no test, and
worse than foot contact) were removed.
"""

import dataclasses
import json
import os
from dataclasses import dataclass, field

import numpy as np

from ..core.errors import TrackingError
from .state import NoiseLevels

#: Accepted values of ``TrackerOptions.baseline``.
BASELINES = (None, "prior-only", "no-model")


def _opt(default, help=None, flag=None, **kw):
    """A dataclass field; ``help`` makes it a command-line flag (``flag`` its name, default from the field)."""
    meta = {} if help is None else {"help": help, "flag": flag}
    if callable(default):
        return field(default_factory=default, metadata=meta, **kw)
    return field(default=default, metadata=meta, **kw)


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
        Surface samples per limb (n_s), at most: a limb at least 20 px wide
        in the image at the last estimate takes half of them
        (:meth:`~.geometry.BodyGeometry.fit_points`; docs/TRACKING.md, "Speed").
    temper : float
        Exponent of the image terms (eq. 5 and the silhouette; 1: the paper's).
        The default 0.1 flattens them against weight collapse: the effective
        sample size after an update is otherwise ~0.1-3 % of N, and the few
        survivors carry the estimate wherever the (biased) image terms pull.
    baseline : {None, "prior-only", "no-model"}
        prior-only: only the terms that do not read the image; no-model: a
        random walk on the joint angles instead of the model.
    ground : bool
        :class:`~cyclic_motion.tracking.terms.ground.GroundTerm`.
    gait : bool
        The root moves by what keeps the stance foot planted
        (:class:`~cyclic_motion.core.foot_contact.FootContact`); off: the
        paper's free random walk on the translation.
    silhouette : bool
        :class:`~cyclic_motion.tracking.terms.silhouette.SilhouetteTerm`.
    feet_row, head_row : bool
        With ``silhouette``: :mod:`~cyclic_motion.tracking.terms.rows`.
    focus : bool
        After each frame the foreground keeps only the components about the
        estimate (:meth:`~cyclic_motion.tracking.foreground.ForegroundModel.focus`):
        another person or moving clutter is not the walker.
    shadows : bool
        Cast shadows are not foreground (:func:`~cyclic_motion.tracking.foreground.cast_shadow`):
        the background darkened, its colour kept, on the floor at the feet or bordered by
        background. On by default: on footage without shadows it takes under 1 % of the walker's
        foreground for shadow. And the walker's own shadow is not background: where the
        clip's background is the floor in it, the lit floor is
        (:func:`~cyclic_motion.tracking.background.static_background`).
    scale : bool
        The body's global scale S in the state (:class:`~cyclic_motion.tracking.state.ModelDynamics`):
        the person's size against the skeleton's, which the feet and head rows
        measure once the floor gives the distance.
    refind : bool
        Search for the walker again (:mod:`~cyclic_motion.tracking.refind`) when the
        filter's per-frame log-evidence falls far below its running level, and re-seed.
        A walker found at another size than the tracked one (by more than 15 %) is not
        taken (docs/TRACKING.md, *Turns*).
    sigma_slope : float
        Of sigma(alpha) (:class:`~cyclic_motion.tracking.likelihood.ImageLikelihood`).
    ground_sigma : float
        Metres: the spread of the body model's lowest point about the floor in
        the tracker's poses. The true feet's lowest rim vertex varies by 5-10 mm
        (sd) over a walk's frames; the tracker's poses are the model's, whose
        fit of a held-out walk moves that point by 24-29 mm RMS (subjects 02 and
        05 under the subject-07 model; ``benchmarks/ground_clearance.py
        --model``). Yet 1 cm tracks better than 3 cm on the people matrix and on
        the cylinder clips (docs/TUNING_LOG.md, *Ground sigma 3 cm*).
    ground_clearance : float
        Metres: how far above the floor the body model's lowest point sits
        on average over a walk (:class:`~cyclic_motion.tracking.terms.ground.GroundTerm`).
        0 for a person in shoes: on the clothed bodies of ``render`` the
        cylinders' lowest point is 2-7 mm below the shoes' floor on average.
        The cylinder body itself has heel-less feet, which touch the floor of
        its own footage only at their lowest and hover above it by 10-25 mm
        on average (``benchmarks/ground_clearance.py`` measures it from the
        mocap: 25 mm for 05_01); footage of it wants that value.
    silhouette_px, feet_row_px, head_row_px : float
        Pixel scales at 640 pixels width (scaled with the width).
    hair : float
        The head row's allowance for hair: the foreground's top may lie up to
        this fraction of the body's image height above the head at no cost
        (:class:`~cyclic_motion.tracking.terms.rows.HeadRowTerm`). 0: the
        person's outline ends at the body model's head.
    resample_threshold : float
        Resample when ESS < this fraction of N.
    block : int
        Particles weighed at once (memory and cache; no effect on the result).
    threads : int
        Threads weighing blocks in parallel (default: up to 2, the cores
        there are; no effect on the result). 1 runs everything in the caller's thread.
    noise : NoiseLevels
        The prior's steps and the initial state's spread.
    """

    particles: int = _opt(10000, "number of particles (default 10000)")
    seed: int = _opt(0, "seeds the filter and the initialisation noise")
    n_points: int = _opt(30, "surface points per limb (default 30; half on a limb >= 20 px wide)", flag="points")
    temper: float = _opt(0.1, "exponent of the image terms (default 0.1; 1 = the paper's likelihood)")
    baseline: str = _opt(None, "prior-only: no image term; no-model: random walk on the joint angles")
    ground: bool = _opt(True, "feet on the known floor")
    gait: bool = _opt(True, "the root moves by the planted foot (off: the paper's random walk)")
    silhouette: bool = _opt(True, "two-sided silhouette from a median background")
    feet_row: bool = _opt(True, "with --silhouette: the feet's lowest image row on the foreground's lower edge")
    head_row: bool = _opt(True, "with --silhouette: the head's highest image row on the foreground's upper edge")
    scale: bool = _opt(True, "estimate the body's global scale (the person's size against the skeleton's)")
    focus: bool = _opt(True, "keep only the foreground about the walker's last estimate (others in the picture, "
                             "moving clutter)")
    shadows: bool = _opt(True, "take the background darkened, its colour kept, on the floor at the feet, for cast "
                               "shadows, not the walker; and a background in the walker's shadow for the lit floor")
    refind: bool = _opt(True, "search for the walker again when the image stops agreeing with the filter "
                              "(a walker who turns round)")
    threads: int = _opt(lambda: min(2, os.cpu_count() or 1),
                        "threads weighing the particles (default: up to 2; no effect on the result)")
    sigma_slope: float = 1.0
    ground_sigma: float = 0.01
    ground_clearance: float = _opt(0.0, "metres: the body model's lowest point's mean height above the floor over a "
                                        "walk (default 0 for a person in shoes; the cylinder body of render's "
                                        "footage hovers 0.01-0.025 above its floor)")
    silhouette_px: float = 6.0
    feet_row_px: float = 3.0
    head_row_px: float = 2.0
    hair: float = _opt(0.03, "head row: the foreground's top may lie up to this fraction of the body's image height "
                             "above the head, for hair (default 0.03; 0 for a bald head or a hat-less cylinder body)")
    resample_threshold: float = 0.5
    block: int = 1024
    noise: NoiseLevels = field(default_factory=NoiseLevels)

    def check(self):
        """Raise TrackingError for an unusable setting."""
        for name in ("particles", "block", "threads"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v <= 0:
                raise TrackingError(f"{_label(name)} must be a positive integer, got {v}")
        if self.n_points < 4:
            raise TrackingError(f"need at least 4 surface points per limb, got {self.n_points}")
        if self.baseline not in BASELINES:
            raise TrackingError(f"unknown baseline {self.baseline!r}; choose from prior-only, no-model")
        if not (self.temper > 0):
            raise TrackingError(f"temper must be positive, got {self.temper}")
        if not (0.0 <= self.hair <= 0.1):
            raise TrackingError(f"hair must be between 0 and 0.1 of the body's image height, got {self.hair}")
        if not (0.0 <= self.ground_clearance <= 0.1):
            raise TrackingError(f"ground clearance must be between 0 and 0.1 m, got {self.ground_clearance}")
        if not (0 < self.resample_threshold <= 1):
            raise TrackingError(f"resample_threshold must be in (0, 1], got {self.resample_threshold}")
        return self

    def as_dict(self):
        """Every setting as plain JSON-able values (``noise`` nested)."""
        return dataclasses.asdict(self)

    def to_json(self):
        return json.dumps(self.as_dict(), sort_keys=True)


@dataclass(frozen=True)
class FootageOptions:
    """How frames are prepared for the tracker.

    Parameters
    ----------
    pyramid : int
        Track on images reduced by this many pyrDown levels.
    blur : float
        Gaussian smoothing of the (reduced) images, pixels: widens the
        likelihood's basin beyond the texture's finest detail.
    """

    pyramid: int = _opt(0, "track on images reduced L times (pyrDown levels)")
    blur: float = _opt(1.0, "Gaussian smoothing of the images, pixels (default 1)")

    def check(self):
        if isinstance(self.pyramid, bool) or not isinstance(self.pyramid, (int, np.integer)) or self.pyramid < 0:
            raise TrackingError(f"pyramid must be an integer >= 0, got {self.pyramid}")
        if not (self.blur >= 0):
            raise TrackingError(f"blur must be >= 0, got {self.blur}")
        return self


def _label(name):
    """How a field is named to a user (the flag's words)."""
    meta = {f.name: f.metadata for f in dataclasses.fields(TrackerOptions)}.get(name, {})
    return (meta.get("flag") or name).replace("_", "-") if meta else name.replace("_", " ")


def cli_fields(cls=TrackerOptions):
    """The fields of ``cls`` that are command-line flags (those with a ``help``)."""
    return [f for f in dataclasses.fields(cls) if "help" in f.metadata]


def field_default(f):
    """The default value of dataclass field ``f``."""
    return f.default_factory() if f.default is dataclasses.MISSING else f.default


def add_arguments(parser, cls=TrackerOptions):
    """Add a flag for every :func:`cli_fields` field of ``cls`` to an argparse parser.

    Booleans become ``--x`` / ``--no-x``; ``baseline`` a choice; numbers take
    their field's type. The defaults are the dataclass's: a flag not given
    leaves the field at its default (argparse's default is None).
    """
    for f in cli_fields(cls):
        flag = (f.metadata.get("flag") or f.name).replace("_", "-")
        default = field_default(f)
        if f.type in (bool, "bool"):
            g = parser.add_mutually_exclusive_group()
            g.add_argument(f"--{flag}", dest=f.name, action="store_true", default=None,
                           help=f"{f.metadata['help']} (default {'on' if default else 'off'})")
            g.add_argument(f"--no-{flag}", dest=f.name, action="store_false", default=None)
        elif f.name == "baseline":
            parser.add_argument(f"--{flag}", dest=f.name, choices=[b for b in BASELINES if b], default=None,
                                help=f.metadata["help"])
        else:
            kind = {"int": int, "float": float}.get(f.type if isinstance(f.type, str) else f.type.__name__, str)
            parser.add_argument(f"--{flag}", dest=f.name, type=kind, default=None, metavar=flag[0].upper(),
                                help=f.metadata["help"])


def from_namespace(args, cls=TrackerOptions):
    """An instance of ``cls`` from the flags :func:`add_arguments` added (those not given keep the defaults)."""
    given = {f.name: getattr(args, f.name) for f in cli_fields(cls) if getattr(args, f.name, None) is not None}
    return cls(**given)
