"""The walker's foreground in each frame, against a static camera's background.

The silhouette term and the feet and head rows (:mod:`.terms`) measure the
body against it. The background is made from a sample of the clip's frames,
at most :data:`~.frames.BACKGROUND_FRAMES` evenly spaced (the sample keeps
memory bounded on long clips): the per-pixel median, or where the walker
covers a pixel in most of them, the colour that stays (:mod:`.background`).
The foreground is ``|I - B| > threshold`` (threshold: 4 robust standard
deviations of ``|I - B|`` over the clip, at least 0.04), opened and closed,
restricted to its large connected components (the head often separates from
the torso at the neck; specks of noise do not survive).

Real footage holds more than the walker: another person, a swaying branch.
Read as the walker's, they move the foreground's upper edge to another
person's head, and the head row makes the body that tall. So the tracker
*focuses* the foreground (:meth:`ForegroundModel.focus`): after each frame it
gives the box of its estimate, and the frames made after that keep only the
components whose centroid lies in the box widened by :data:`FOCUS_MARGIN`
of its height (a walker moves a few pixels a frame; the head's top, the soles
and the hands lie outside the joints' box).
"""

from typing import NamedTuple

import functools

import cv2
import numpy as np

from .background import LIT_MIN_INTERIOR, LIT_TEXTURE, darkened, static_background, texture_correlation
from .kernels import difference_shadow, label_flags

#: A cast shadow is the background darkened by a factor in this range, its colour kept (the
#: brightness-and-chromaticity test of Prati, Mikic, Trivedi and Cucchiara, PAMI 2003, which
#: OpenCV's MOG2 uses with ``detectShadows``): such pixels are not foreground.
SHADOW_DARKENING = (0.5, 0.9)
#: ... and the colour distortion ``|I - a B| / (a |B|)`` of a shadow pixel is at most this (a
#: shadow is lit by the sky and the room, not the light it hides, so its colour shifts a little).
SHADOW_DISTORTION = 0.1
#: A shadow-coloured patch is the walker's own (a dark fold, trousers over a darker floor), not a
#: cast shadow, when its lowest row lies above the foreground's lowest by more than this fraction
#: of the foreground's height (a shadow on the floor starts at the feet) ...
SHADOW_FLOOR_BAND = 0.05
#: ... and at least this fraction of its outer border is the walker's foreground (a shadow on a
#: wall or a box above the floor is bordered by background).
SHADOW_OWN_BORDER = 0.3
#: Patches smaller than this fraction of the walker's other foreground are not cast shadow: a dark
#: shoe's edge blends with the floor into a few shadow-coloured pixels, at the soles the feet row reads.
SHADOW_MIN_FRACTION = 0.005

#: The foreground's opening and closing element (and the one the shadow test's bridges are opened with).
_CLEAN = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (3, 3))

#: Foreground components kept beside the largest: at least this many pixels and this fraction of it.
MIN_COMPONENT_PX = 20
MIN_COMPONENT_FRACTION = 0.02


#: The focus box is the estimate's joints' box widened by these fractions of its height (across, up/down).
FOCUS_MARGIN = (0.5, 0.3)
#: ... and by this many pixels.
FOCUS_PAD_PX = 8.0


def focus_box(pixels):
    """The focus box (u0, v0, u1, v1) about image points (n, 2) of the walker's joints."""
    u0, v0 = np.min(pixels, axis=0)
    u1, v1 = np.max(pixels, axis=0)
    h = v1 - v0
    du, dv = FOCUS_MARGIN[0] * h + FOCUS_PAD_PX, FOCUS_MARGIN[1] * h + FOCUS_PAD_PX
    return (float(u0 - du), float(v0 - dv), float(u1 + du), float(v1 + dv))


class Foreground(NamedTuple):
    """One frame's foreground, as the terms measure against it.

    Parameters
    ----------
    dist : ndarray, shape (H, W), float32
        Distance to the foreground (0 on it).
    samples : ndarray, shape (2, n_fg), float32
        Outline pixels (x, y), evenly spaced along the outline.
    outline_px : float
        Length of the outline in pixels.
    area : float
        Foreground pixels.
    bottom, top : float
        The foreground's lowest and highest image rows (its lower and upper edges,
        pixel centres at integers).
    """

    dist: np.ndarray
    samples: np.ndarray
    outline_px: float
    area: float
    bottom: float
    top: float


def cast_shadow(fg, shadow, box=None, frame=None, background=None):
    """The shadow-coloured foreground pixels that are cast shadow, not the walker, bool (H, W).

    The brightness-and-colour test alone also takes parts of the walker for
    shadow wherever its clothes look like the background darkened (2-8 % of
    a clothed walker's foreground, and of the tracker's own grey body). A cast
    shadow lies on the floor and starts at the feet, or on a surface it is
    cast on, bordered by background. So each connected patch of shadow-coloured
    foreground stays the walker's when its lowest row is more than
    :data:`SHADOW_FLOOR_BAND` of the walker's height above the foreground's
    lowest row and at least :data:`SHADOW_OWN_BORDER` of its border is other
    foreground, or when it is smaller than :data:`SHADOW_MIN_FRACTION` of the
    walker's other foreground.

    With the frame and its background, a patch whose texture does not
    follow the background's is the walker's too, wherever it lies: a shadow
    darkens the floor and keeps its texture, while dark trousers over a dark
    floor show their own folds (:func:`~.background.texture_correlation` below
    :data:`~.background.LIT_TEXTURE` over at least
    :data:`~.background.LIT_MIN_INTERIOR` interior pixels; the test that keeps
    the lit background, :mod:`.background`). Without that test, such a patch
    at a walker's feet, coming towards the camera, was taken for her shadow and
    cut the shoe off.

    Parameters
    ----------
    fg : ndarray, shape (H, W), bool
        Pixels that differ from the background.
    shadow : ndarray, shape (H, W), bool
        Pixels coloured as the background in shadow.
    box : tuple of float, optional
        The focus box (u0, v0, u1, v1): the walker's lowest and highest rows
        are read inside it (another person nearer the camera stands lower).
    frame, background : ndarray, shape (H, W, 3), optional
        The colour frame and its background (BGR), for the texture test.
    """
    s = shadow & fg
    if not s.any():
        return s
    rest = fg & ~s
    r0 = c0 = 0
    if box is not None:
        c0, r0 = max(int(box[0]), 0), max(int(box[1]), 0)
        rest = rest[r0:max(int(np.ceil(box[3])), r0 + 1), c0:max(int(np.ceil(box[2])), c0 + 1)]
    rows = np.nonzero(np.count_nonzero(rest, axis=1) >= 3)[0]
    if rows.size == 0:
        return s
    top, bottom = r0 + rows[0], r0 + rows[-1]
    n, labels, stats, _ = cv2.connectedComponentsWithStats(s.astype(np.uint8), connectivity=8)
    lowest = stats[:, cv2.CC_STAT_TOP] + stats[:, cv2.CC_STAT_HEIGHT] - 1
    # Each patch's outer border: the pixels its 3x3 dilation adds (labels dilate as their maximum).
    grown = cv2.dilate(labels.astype(np.float32), np.ones((3, 3), np.uint8))
    border = (grown > 0) & ~s
    of = grown[border].astype(np.intp)
    own_border = (np.bincount(of, weights=fg[border], minlength=n)
                  / np.maximum(np.bincount(of, minlength=n), 1))
    own = (lowest < bottom - SHADOW_FLOOR_BAND * (bottom - top)) & (own_border >= SHADOW_OWN_BORDER)
    own |= stats[:, cv2.CC_STAT_AREA] < SHADOW_MIN_FRACTION * np.count_nonzero(rest)
    if frame is not None:
        own |= _own_texture(labels, n, stats, frame, background)
    own |= _bridges(grown, lowest, border, fg & ~(s & ~_flagged(labels, own)))
    own[0] = False
    return s & ~_flagged(labels, own)


def _own_texture(labels, n, stats, frame, background):
    """Which shadow-coloured patches show a texture of their own, not the background's, bool (n,).

    Measured inside the patches' bounding box, not the whole frame.
    """
    x0, y0 = stats[1:, cv2.CC_STAT_LEFT].min(), stats[1:, cv2.CC_STAT_TOP].min()
    x1 = (stats[1:, cv2.CC_STAT_LEFT] + stats[1:, cv2.CC_STAT_WIDTH]).max()
    y1 = (stats[1:, cv2.CC_STAT_TOP] + stats[1:, cv2.CC_STAT_HEIGHT]).max()
    window = np.s_[y0:y1, x0:x1]
    correlation, interior = texture_correlation(frame[window], background[window], labels[window], n)
    return (interior >= LIT_MIN_INTERIOR) & (correlation < LIT_TEXTURE)


def _flagged(labels, flags):
    """``flags[labels]``, bool (H, W), of a cv2 label image (compiled: :func:`~.kernels.label_flags`)."""
    out = np.empty(labels.shape, bool)
    label_flags(np.ascontiguousarray(labels), np.ascontiguousarray(flags, dtype=bool), out)
    return out


def _bridges(grown, lowest, border, rest):
    """Which shadow-coloured patches join the walker to its foot, bool (n,).

    A cast shadow lies beside the walker, so taking it away leaves the walker
    whole. A patch that touches the walker's largest part and another part
    (at least :data:`MIN_COMPONENT_PX` after a 3x3 opening, as the foreground
    is cleaned) reaching lower than the patch is the walker's own: a dark
    trouser hem between a leg and its shoe, or a shoe's upper above its sole.
    Taken for shadow, it would cut the foot off, and the foot, now a small
    component, would be dropped from the foreground. Specks of the floor left
    inside a shadow lie within its rows.

    Parameters
    ----------
    grown : ndarray, shape (H, W), float32
        The patches' labels dilated by 3x3 (their maximum; 0: none).
    lowest : ndarray, shape (n,), int
        Each patch's lowest row.
    border : ndarray, shape (H, W), bool
        The patches' outer borders.
    rest : ndarray, shape (H, W), bool
        The foreground but for the patches still taken for cast shadow.
    """
    n = len(lowest)
    m = cv2.morphologyEx(rest.astype(np.uint8), cv2.MORPH_OPEN, _CLEAN)
    k, parts, stats, _ = cv2.connectedComponentsWithStats(m, connectivity=8)
    if k <= 2:
        return np.zeros(n, bool)
    area = stats[:, cv2.CC_STAT_AREA].copy()
    area[0] = 0
    body = int(np.argmax(area))
    part_lowest = stats[:, cv2.CC_STAT_TOP] + stats[:, cv2.CC_STAT_HEIGHT] - 1
    on = border & _flagged(parts, area >= MIN_COMPONENT_PX)
    patch, part = grown[on].astype(np.intp), parts[on]
    touches_body = np.zeros(n, bool)
    touches_body[patch[part == body]] = True
    below = (part != body) & (part_lowest[part] > lowest[patch])
    foot = np.zeros(n, bool)
    foot[patch[below]] = True
    return touches_body & foot


class ForegroundModel:
    """Per-frame :class:`Foreground` of a clip.

    Each frame's foreground is made when it is first asked for, from the
    colour frame (which separates the walker from the background far better
    than grey), and the last few are kept.

    Parameters
    ----------
    frames : FrameSource
        Its :meth:`~.frames.FrameSource.background_sample` and colour frames.
    n_fg : int
        Outline samples per frame.
    shadows : bool
        Take pixels that are the background darkened, its colour kept, for
        cast shadows rather than foreground (colour frames only). A walker's
        shadow on the floor otherwise widens the foreground the silhouette and
        the feet row read.
    fps : float, optional
        The clip's frame rate: the time the background sample spans
        (:func:`~.background.static_background`).
    """

    def __init__(self, frames, n_fg=32, shadows=True, fps=None):
        self.frames = frames
        sample = frames.background_sample()
        # Grey footage has no colour to tell a shadow from a dark walker by.
        colour = sample.ndim == 4 and float(np.ptp(sample[:: max(1, len(sample) // 8)], axis=3).max()) > 0
        self.shadows = bool(shadows) and colour
        self.background = static_background(sample, None if fps is None else len(frames) / float(fps),
                                            shadow=(SHADOW_DARKENING, SHADOW_DISTORTION) if self.shadows else None)
        self.n_fg = int(n_fg)
        # The threshold's robust spread from every (n // 20)-th sample frame's difference image.
        diffs = [self._difference(f) for f in sample[:: max(1, len(sample) // 20)]]
        mad = float(np.median(np.stack(diffs)))
        self.threshold = max(4.0 * 1.4826 * mad, 0.04)
        self.box, self.boxes = None, {}
        self._at = functools.lru_cache(maxsize=4)(self._of_frame)
        self._ahead = None      # (t, differs, shadow) of prefetch(t)

    def __len__(self):
        return len(self.frames)

    def forget(self):
        """Drop the frames made so far (made again, with their focus, when asked for)."""
        self._at.cache_clear()

    def focus(self, box, frame=None):
        """Keep only the components centred in ``box`` (u0, v0, u1, v1) (None: all).

        Without ``frame``, in the frames made from now on (the tracker's focus
        on its last estimate); with it, in that frame whenever it is made (the
        walker search's lock-on, :func:`~.walker_search.lock_on`), which takes
        precedence.
        """
        box = None if box is None else tuple(float(b) for b in box)
        if frame is None:
            self.box = box
        else:
            self.boxes[int(frame)] = box

    def __getitem__(self, t):
        """The :class:`Foreground` of frame ``t``, or None without any."""
        return self._at(int(t))

    def prefetch(self, t):
        """Decode frame ``t`` and make its pixel tests (:meth:`differs`) ahead of its :class:`Foreground`.

        What does not depend on the focus box, so the tracker makes it while
        it finishes the frame before (whose estimate sets the box); the
        Foreground made later is the same as without it. One frame is kept.
        """
        self._ahead = (int(t), *self.differs(self.frames.colour(t)))

    def _of_frame(self, t):
        frame = self.frames.colour(t)
        box = self.boxes.get(t, self.box)
        ahead = self._ahead
        differs, shadow = ahead[1:] if ahead is not None and ahead[0] == t else self.differs(frame)
        if self.shadows:   # the cast shadow (:func:`cast_shadow`) is not the walker
            differs &= ~cast_shadow(differs, shadow, box, frame, self.background)
        return self._foreground(differs, box)

    def differs(self, frame):
        """The pixels of ``frame`` that differ from the background, and those of them shadow-coloured.

        ``_difference(frame) > threshold`` and, with :attr:`shadows`,
        :meth:`shadow` of those pixels (else none), both bool (H, W). A colour
        uint8 frame takes one compiled pass (:func:`~.kernels.difference_shadow`,
        the same booleans).
        """
        frame = np.asarray(frame)
        if frame.dtype == np.uint8 and frame.ndim == 3 and self.background.shape == frame.shape \
                and self.background.dtype == np.float32:
            differs = np.empty(frame.shape[:2], bool)
            shadow = np.empty(frame.shape[:2], bool)
            difference_shadow(np.ascontiguousarray(frame), np.ascontiguousarray(self.background),
                              np.float32(self.threshold), self.shadows,
                              (np.float32(SHADOW_DARKENING[0]), np.float32(SHADOW_DARKENING[1])),
                              np.float32(SHADOW_DISTORTION), differs, shadow)
            return differs, shadow
        differs = self._difference(frame) > self.threshold
        return differs, (self.shadow(frame, differs) if self.shadows else np.zeros_like(differs))

    def shadow(self, frame, where=None):
        """Pixels of a colour frame (H, W, 3) coloured as the background in shadow, bool (H, W).

        ``where`` (bool (H, W)) limits the test to those pixels (the
        foreground: the test reads only the few pixels that differ).
        """
        if where is None:
            where = np.ones(frame.shape[:2], bool)
        out = np.zeros(frame.shape[:2], bool)
        out[where] = darkened(frame[where].astype(np.float32), self.background[where], SHADOW_DARKENING,
                              SHADOW_DISTORTION)
        return out

    def _difference(self, frame):
        """|I - B| in [0, 1], the largest over colour channels."""
        # cv2.absdiff and two maxima of the channel views: the same numbers as np.abs(I - B).max(axis=2)
        # in a twentieth of the time (1 against 20 ms at 640x480; numpy's reduction over a last axis of 3 is slow).
        d = cv2.absdiff(np.asarray(frame).astype(np.float32), self.background)
        if d.ndim == 3:
            d = np.maximum(np.maximum(d[..., 0], d[..., 1]), d[..., 2])
        return d / 255.0 if np.asarray(frame).dtype == np.uint8 else d

    def _foreground(self, differs, box=None):
        """The :class:`Foreground` of one frame's pixels that differ from the background (bool (H, W)), or None."""
        m = differs.astype(np.uint8)
        m = cv2.morphologyEx(cv2.morphologyEx(m, cv2.MORPH_OPEN, _CLEAN), cv2.MORPH_CLOSE, _CLEAN)
        n, labels, stats, centroids = cv2.connectedComponentsWithStats(m)
        if n <= 1:
            return None
        area = stats[1:, cv2.CC_STAT_AREA]
        if box is not None:
            u0, v0, u1, v1 = box
            cu, cv = centroids[1:, 0], centroids[1:, 1]
            area = np.where((cu >= u0) & (cu <= u1) & (cv >= v0) & (cv <= v1), area, 0)
            if not area.any():
                return None
        keep = 1 + np.nonzero(area >= max(MIN_COMPONENT_PX, MIN_COMPONENT_FRACTION * area.max()))[0]
        if keep.size == 0:   # only specks (in the focus)
            return None
        kept = np.zeros(n, bool)
        kept[keep] = True
        fg = _flagged(labels, kept)
        dist = cv2.distanceTransform((~fg).astype(np.uint8), cv2.DIST_L2, 3)
        # The foreground's outline, sampled evenly along its length: where the body
        # leaves foreground uncovered, some of the outline lies outside the body.
        contours, _ = cv2.findContours(fg.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
        outline = np.concatenate([c[:, 0, :] for c in contours]).astype(np.float32)   # (P, 2) x, y
        pick = np.linspace(0, len(outline), min(self.n_fg, len(outline)), endpoint=False).astype(int)
        samples = outline[pick].T
        rows = np.nonzero(fg.any(axis=1))[0]
        return Foreground(dist, samples, float(len(outline)), float(fg.sum()), float(rows.max()) + 0.5,
                          float(rows.min()) - 0.5)

    def distance(self, t):
        """Distance (pixels) to the foreground of frame ``t``, (H, W) float32 (0 on it), or None without any."""
        m = self[t]
        return None if m is None else m.dist

    def bottom(self, t):
        """The foreground's lowest image row in frame ``t`` (its lower edge), or None without foreground."""
        m = self[t]
        return None if m is None else m.bottom

    def top(self, t):
        """The foreground's highest image row in frame ``t`` (its upper edge), or None without foreground."""
        m = self[t]
        return None if m is None else m.top

    def mask(self, t):
        """Foreground of frame ``t`` as bool (H, W), or None."""
        m = self[t]
        return None if m is None else m.dist == 0
