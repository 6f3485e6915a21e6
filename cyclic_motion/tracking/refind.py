"""Finding the walker again when the image stops agreeing with the filter (a turn, a lost track).

The heading steps 0.004 rad per frame (docs/TRACKING.md: why it is small),
so a walker who turns round in a second leaves the filter behind. The filter
notices: its per-frame log-evidence ``log p(I_t | I_<t)``
(:attr:`Tracker.log_evidence <.engine.Tracker>`, ``result.npz``'s
``log_evidence``) drops far below its running level. :class:`Watch` decides
when ("several frames in a row more than ``drop`` robust spreads below the
running median"); :func:`follow` then runs the walker search
(:func:`~.walker_search.find_walker`) on the frames from there and re-seeds
the filter with a cloud about what it finds, if what it finds explains the
frames better (per frame) than the filter has lately. The level is that of
the frames before the loss; while the evidence stays low the search runs
again after a cooldown (a search in the middle of a turn finds a heading the
walker is still turning away from).
"""

from dataclasses import dataclass, replace

import numpy as np

from ..core.errors import TrackingError
from .walker_search import SearchOptions, find_walker


@dataclass
class Watch:
    """When the filter's per-frame log-evidence falls far below its running level.

    Parameters
    ----------
    window : int
        Frames of the running level (median and MAD of the last ``window``).
    drop : float
        A frame is low when below the median by more than ``drop`` robust
        standard deviations (1.4826 MAD), by more than the median's own size
        (twice as improbable per frame, in log terms) and by at least
        ``min_nats``. The median's size keeps the test from following a slow
        decline: a walker turning away from the filter's heading lowers the
        evidence over several frames, and frames not yet low enter the level.
    min_nats : float
    patience : int
        Low frames in a row that call for a search.
    cooldown : int
        Frames after a search before the next (the level is kept: a search
        that did not find the walker again is followed by another).
    backoff : int
        Each search in a row that is not taken doubles the cooldown, up to
        ``2**backoff`` times it: where the evidence has fallen for good (the
        walker half hidden to the end), the searches thin out instead of
        running every ``cooldown`` frames to the clip's end.
    """

    window: int = 20
    drop: float = 3.0
    min_nats: float = 5.0
    patience: int = 4
    cooldown: int = 10
    backoff: int = 5

    def __post_init__(self):
        self.history, self.recent, self.low, self.wait, self.misses = [], [], 0, 0, 0

    def searched(self, taken=True):
        """A search ran (``taken``: it re-seeded the filter): count the low frames anew after the cooldown."""
        self.misses = 0 if taken else min(self.misses + 1, self.backoff)
        self.low, self.wait = 0, self.cooldown * 2 ** self.misses

    def update(self, evidence):
        """Add a frame's log-evidence; True when the filter has lost the walker."""
        h = self.history
        self.recent = (self.recent + [float(evidence)])[-self.patience:]
        if self.wait > 0:
            self.wait -= 1
        if len(h) >= self.window:
            level = np.median(h[-self.window:])
            spread = 1.4826 * np.median(np.abs(np.array(h[-self.window:]) - level))
            if evidence < level - max(self.drop * spread, abs(level), self.min_nats):
                self.low += 1
                # Low frames do not enter the level: a track being lost would lower it.
                return self.low >= self.patience and self.wait == 0
        self.low = 0
        h.append(float(evidence))
        return False


class _Window:
    """Frames ``start..`` of a clip as a clip of their own (for the search from a later frame)."""

    def __init__(self, frames, start):
        self.frames, self.start = frames, int(start)

    def __len__(self):
        return len(self.frames) - self.start

    def __getitem__(self, t):
        return self.frames[self.start + int(t)]

    def colour(self, t):
        return self.frames.colour(self.start + int(t))

    @property
    def shape(self):
        return (len(self),) + tuple(self.frames.shape[1:])


class _ForegroundWindow(_Window):
    """A :class:`~.foreground.ForegroundModel` seen from frame ``start`` on."""

    def distance(self, t):
        return self.frames.distance(self.start + int(t))

    def bottom(self, t):
        return self.frames.bottom(self.start + int(t))

    def top(self, t):
        return self.frames.top(self.start + int(t))

    def mask(self, t):
        return self.frames.mask(self.start + int(t))

    def focus(self, box, frame=None):
        self.frames.focus(box, None if frame is None else self.start + int(frame))

    def forget(self):
        self.frames.forget()


def refound(tracker, search=SearchOptions(), seed=0):
    """The walker searched for from the tracker's last frame on; the cloud about it, or None without a walker.

    Returns
    -------
    particles : Particles or None
    report : dict
        The search's ``init_*`` report (empty without a walker).
    """
    problem, t = tracker.problem, tracker.frame - 1
    if len(problem.frames) - t < search.frames:
        return None, {}
    fg = tracker.term("silhouette")
    if fg is None:
        return None, {}
    window = replace(problem, frames=_Window(problem.frames, t), foreground=_ForegroundWindow(fg.foreground, t))
    try:
        found = find_walker(window, replace(tracker.options, seed=seed), search)
    except TrackingError:
        return None, {}
    rng = np.random.default_rng([seed, 4, t])
    return tracker.dynamics.init(found.start, tracker.options.particles, rng), found.report


#: A re-found walker is the one tracked only within this fraction of the tracked size.
SIZE_TOLERANCE = 0.15


def same_size(tracker, scale, frames=10):
    """Whether ``scale`` is within :data:`SIZE_TOLERANCE` of the tracker's size over its last ``frames``."""
    tracked = float(np.median(tracker.result()["scale"][-frames:]))
    return abs(np.log(scale / tracked)) <= np.log1p(SIZE_TOLERANCE)


def follow(tracker, watch=None, search=SearchOptions()):
    """:meth:`Tracker.run <.engine.Tracker.run>` that finds the walker again when the filter loses it.

    A generator of :class:`~.engine.Progress`, as ``run``; without
    ``options.refind`` it is ``run``. Each re-seed is kept in
    ``tracker.refinds`` (frame, heading in degrees) and the result's
    ``refind_frames`` and ``refind_headings``.
    """
    watch = Watch() if watch is None else watch
    try:
        while not tracker.done:
            progress = tracker.step()
            if tracker.options.refind and progress.frame > 0 and watch.update(tracker.last_evidence):
                foreground = getattr(tracker.term("silhouette"), "foreground", None)
                kept = dict(foreground.boxes) if foreground is not None else None
                particles, report = refound(tracker, search, tracker.options.seed + progress.frame)
                # Re-seed only for a walker found that explains the frames better per frame than the filter
                # has lately (the search's short filter looked ahead; the filter's evidence is of the last frames).
                # A person keeps their size through a turn: a walker found at another size is someone or
                # something else (the real clip: the woman below the man on the box, found 1.5 times too big).
                taken = particles is not None and float(report["init_score"]) / int(report["init_frames"]) > \
                    np.mean(watch.recent) and same_size(tracker, float(report["init_scale"]))
                if taken:
                    tracker.reseed(particles)
                    tracker.refinds.append((progress.frame, float(report["init_heading"])))
                elif kept is not None:
                    # Not re-seeded: the search's lock-on must not steer the frames to come.
                    foreground.boxes = kept
                    foreground.forget()
                watch.searched(taken)
            yield progress
    finally:
        tracker.close()
