"""The static camera's background: per pixel, the colour the clip holds most often, unchanged.

The per-pixel median of a sample of frames is the background wherever the
walker covers a pixel in fewer than half of them, which a walker crossing the
view does. A walker coming towards the camera, or away from it, stays in the
same columns for the whole clip, and the pixels below their feet at the start
are covered by their legs later on in more than half of a short clip: the
median there is the walker's trousers, and the first frames' foreground gets a
*ghost* below the feet (28 px on a 60-frame head-on clip), which the feet row
and the walker search read as the walker's soles, half a metre too near.

The background is the colour that stays: a static pixel shows it, up to the
noise, in every frame the walker leaves it uncovered, while the walker's moving
limbs and textures show many colours. So where the median is shared by fewer
than :data:`STABLE_FRACTION` of the sample frames, the background is the *mode*:
the sample colour that the most frames lie within the noise tolerance of, and
the mean of those frames. A planted foot also stays, for up to about 0.7 s:
samples spanning less than :data:`MODE_MIN_SECONDS` keep the median.

A walker's own cast shadow stays too. In a low light it is long, and on a
walker coming towards the camera or going away it lies over the same floor for
most of a short clip: the median there is the floor in shadow, and the frames
where the floor is lit get a bright ghost beside the walker's feet, which the
feet row and the walker search read as the walker's soles (on a Cycles
render of an oblique walk in a 35-degree light, the footprints' travel came
out 57 degrees off and the automatic start failed). A cast shadow is never
the background: with ``shadow`` given, where at least :data:`LIT_FRACTION` of
the sample frames show the chosen background *lit* (the background is that
frame darkened by the shadow test's factor, its colour kept, and the frame
differs from it by more than the noise) and agree with each other within the
noise, the background is the mean of those frames.

A head-on walker's dark trousers can pass that test too: they cover the same
pixels in many frames, and over a darker floor of nearly the same hue they
look like the floor lit (on a walker 15 degrees off the camera's axis, 137
pixels about the ankles; the background there became the trousers, the shoe
was cut off, and the body was placed 200 mm too far). A lit floor shows the
floor's own texture brightened; clothes show theirs. So each connected region
of lit colour is kept only where its texture follows the background's
(:func:`texture_follows`: the correlation of their image gradients, the
texture test of shadow detection surveyed by Sanin, Sanderson and Lovell,
Pattern Recognition 2012), measured inside the region: a region too small or
too plain to measure keeps the background in shadow.
"""

import cv2
import numpy as np

#: The noise tolerance: frames within this many levels (of 255, the largest over the colour
#: channels) of a pixel's background show the background; 3 robust standard deviations of the
#: sample's deviation from the median, at least this.
MIN_TOLERANCE = 6.0
#: A pixel whose median is shared by at least this fraction of the sample keeps the median.
STABLE_FRACTION = 0.5
#: The mode's candidates: at most this many sample frames, evenly spaced.
MODE_CANDIDATES = 24
#: Unsettled pixels resolved at a time (memory: candidates x frames x this, int16).
CHUNK = 2048
#: The mode needs a sample spanning at least this many seconds: a planted foot stands still for up to
#: about 0.7 s, so in a shorter span it can be the colour that stays (the median then shows it as a
#: ghost, which the terms tolerate better than a foot that is missing).
MODE_MIN_SECONDS = 1.5
#: The lit floor replaces a background in shadow when at least this fraction of the sample shows it
#: and agrees on it within the noise (chosen on a development clip, docs/TUNING_LOG.md, *The walker's
#: shadow in the background*).
LIT_FRACTION = 0.2
#: A region of lit colour replaces the background only where its image gradients and the
#: background's correlate at least this much (lit floor regions 0.90-0.94 on the Cycles clips; the
#: trousers' fragments on the head-on clip too small to measure, a stray region 0.33).
LIT_TEXTURE = 0.5
#: ... measured over at least this many pixels of the region's interior (the region eroded by the
#: gradient's 3 x 3 window, so that the region's own edge is not read as texture).
LIT_MIN_INTERIOR = 25


def static_background(sample, seconds=None, shadow=None):
    """The background of a static camera's frames.

    Parameters
    ----------
    sample : ndarray, shape (n, H, W, 3) or (n, H, W), uint8
        Frames spread over the clip.
    seconds : float, optional
        The time the sample spans; under :data:`MODE_MIN_SECONDS` the median
        alone (None: the mode is used).
    shadow : tuple, optional
        The shadow test's ``((lowest, highest) darkening, colour distortion)``
        (:data:`.foreground.SHADOW_DARKENING`, :data:`.foreground.SHADOW_DISTORTION`):
        a background in the walker's cast shadow is replaced by the lit colour
        (module docstring). Colour samples only; None: not done.

    Returns
    -------
    ndarray, shape (H, W, 3) or (H, W), float32
        The median, and the mode where the median is unsettled, and the lit
        colour where those are in shadow (module docstring).
    """
    s = np.asarray(sample)
    background = np.median(s, axis=0).astype(np.float32)
    n = len(s)
    if n < 4 or (seconds is not None and seconds < MODE_MIN_SECONDS):
        return background
    ref = np.round(background).astype(np.uint8)
    dev = np.stack([_deviation(f, ref) for f in s])                       # (n, H, W) uint8
    tolerance = max(MIN_TOLERANCE, 3.0 * 1.4826 * float(np.median(dev[:, ::4, ::4])))
    shared = np.count_nonzero(dev <= tolerance, axis=0)                   # (H, W)
    unsettled = np.nonzero(shared < STABLE_FRACTION * n)
    if unsettled[0].size:
        background = _mode(s, background, shared, unsettled, tolerance)
    if shadow is not None and s.ndim == 4:
        background = _unshadowed(s, background, tolerance, *shadow)
    return background


def _mode(s, background, shared, unsettled, tolerance):
    """The background with its unsettled pixels the sample's mode where more frames share it than the median."""
    n = len(s)
    values = s[:, unsettled[0], unsettled[1]].astype(np.int16)            # (n, k[, 3])
    if values.ndim == 2:
        values = values[..., None]
    candidates = np.unique(np.linspace(0, n - 1, min(n, MODE_CANDIDATES)).round().astype(int))
    mode = np.empty(values.shape[1:], np.float32)
    count = np.empty(values.shape[1], np.int64)
    for a in range(0, values.shape[1], CHUNK):
        v = values[:, a:a + CHUNK]                                         # (n, c, ch)
        c = v[candidates]                                                  # (m, c, ch)
        near = np.ones((len(candidates), n, v.shape[1]), bool)
        for ch in range(v.shape[2]):
            near &= np.abs(c[:, None, :, ch] - v[None, :, :, ch]) <= tolerance
        counts = near.sum(axis=1)                                          # (m, c)
        best = np.argmax(counts, axis=0)
        chosen = near[best, :, np.arange(v.shape[1])]                      # (c, n): frames near the mode
        count[a:a + CHUNK] = counts[best, np.arange(v.shape[1])]
        mode[a:a + CHUNK] = (np.einsum("cn,ncx->cx", chosen, v.astype(np.float32))
                             / np.maximum(chosen.sum(axis=1), 1)[:, None])
    better = count > shared[unsettled]
    out = background.reshape(background.shape[:2] + (-1,))
    out[unsettled[0][better], unsettled[1][better]] = mode[better]
    return out.reshape(background.shape)


def _unshadowed(s, background, tolerance, darkening, distortion):
    """The background (H, W, 3) with the pixels where it is the lit colour in shadow turned to that colour.

    Parameters
    ----------
    s : ndarray, shape (n, H, W, 3), uint8
    background : ndarray, shape (H, W, 3), float32
    tolerance : float
        The noise tolerance, levels.
    darkening : (float, float)
        A shadow's range of brightness factors.
    distortion : float
        A shadow's largest colour distortion.
    """
    n = len(s)
    ref = np.round(background).astype(np.uint8)
    dev = np.stack([_deviation(f, ref) for f in s])                       # (n, H, W) uint8
    # a lit frame differs from the background by more than the noise: only such pixels can change
    where = np.nonzero(np.count_nonzero(dev > tolerance, axis=0) >= LIT_FRACTION * n)
    if where[0].size == 0:
        return background
    I = s[:, where[0], where[1]].astype(np.float32)                       # (n, k, 3)
    # the background is the lit frame darkened, its colour kept, and the two differ beyond the noise
    lit = darkened(np.broadcast_to(background[where], I.shape), I, darkening, distortion)
    lit &= dev[:, where[0], where[1]] > tolerance
    count = lit.sum(axis=0)
    keep = count >= LIT_FRACTION * n
    if not keep.any():
        return background
    I, lit = I[:, keep], lit[:, keep]
    with np.errstate(invalid="ignore"):
        centre = np.nanmedian(np.where(lit[..., None], I, np.nan), axis=0)  # (k', 3)
    # the lit frames agree on one colour (the walker's clothes, a brighter colour of the floor's hue
    # where it happens, vary from frame to frame)
    near = lit & (np.abs(I - centre[None]).max(axis=2) <= tolerance)
    good = near.sum(axis=0) >= LIT_FRACTION * n
    lit_colour = np.einsum("nk,nkc->kc", near, I) / np.maximum(near.sum(axis=0), 1)[:, None]
    out = background.copy()
    rows, cols = where[0][keep][good], where[1][keep][good]
    out[rows, cols] = lit_colour[good]
    changed = np.zeros(background.shape[:2], bool)
    changed[rows, cols] = True
    n_regions, labels = cv2.connectedComponents(changed.astype(np.uint8), connectivity=8)
    follows = texture_follows(out, background, labels, n_regions)
    back = changed & ~follows[labels]
    out[back] = background[back]
    return out


def texture_follows(image, background, labels, n):
    """Whether each labelled region of ``image`` shows the background's texture, bool (n,) (label 0: False).

    Its :func:`texture_correlation` is at least :data:`LIT_TEXTURE`, over at
    least :data:`LIT_MIN_INTERIOR` interior pixels: the same surface lit
    differently has the same edges, scaled, while something else in front of
    it has its own.

    Parameters
    ----------
    image, background : ndarray, shape (H, W, 3)
        BGR, as the frames are decoded.
    labels : ndarray, shape (H, W), int32
        Regions 1 .. n-1 (0: none).
    n : int
        The number of labels.
    """
    correlation, interior = texture_correlation(image, background, labels, n)
    return (interior >= LIT_MIN_INTERIOR) & (correlation >= LIT_TEXTURE)


def texture_correlation(image, background, labels, n):
    """The correlation of two images' grey-level gradients (3 x 3 Sobel) inside each labelled region.

    Measured over each region's interior (the region eroded by the gradient's
    window, so that its own edge is not read as texture).

    Parameters
    ----------
    image, background : ndarray, shape (H, W, 3)
        BGR.
    labels : ndarray, shape (H, W), int32
        Regions 1 .. n-1 (0: none).
    n : int
        The number of labels.

    Returns
    -------
    correlation : ndarray, shape (n,)
        In [-1, 1]; 0 for a region without interior or gradient (and label 0).
    interior : ndarray, shape (n,), int
        Each region's interior pixels.
    """
    inner = cv2.erode((labels > 0).astype(np.uint8), np.ones((3, 3), np.uint8)) > 0
    # an interior pixel's 3 x 3 window lies in the union, and being 8-connected it lies in one region: the
    # union's interior is each region's own, and the gradients there read only that region's pixels
    at = labels[inner]
    if at.size == 0:
        return np.zeros(n), np.zeros(n, int)

    def gradients(im):
        grey = cv2.cvtColor(np.asarray(im, np.float32), cv2.COLOR_BGR2GRAY)
        return cv2.Sobel(grey, cv2.CV_32F, 1, 0, ksize=3)[inner], cv2.Sobel(grey, cv2.CV_32F, 0, 1, ksize=3)[inner]

    (ix, iy), (bx, by) = gradients(image), gradients(background)
    interior = np.bincount(at, minlength=n)
    cross = np.bincount(at, weights=ix * bx + iy * by, minlength=n)
    energy = np.bincount(at, weights=ix * ix + iy * iy, minlength=n) * np.bincount(at, weights=bx * bx + by * by,
                                                                                   minlength=n)
    with np.errstate(invalid="ignore", divide="ignore"):
        correlation = np.where(energy > 0, cross / np.sqrt(energy), 0.0)
    correlation[0], interior[0] = 0.0, 0
    return correlation, interior


def darkened(frame, background, darkening, distortion):
    """Whether each pixel of ``frame`` is ``background`` darkened, its colour kept (the shadow test), bool (...).

    The brightness-and-chromaticity test of Prati, Mikic, Trivedi and
    Cucchiara (PAMI 2003), as in OpenCV's MOG2 with ``detectShadows``: the
    frame's brightness along the background's colour, ``a = I.B / |B|^2``, is
    in ``darkening`` and the colour distortion ``|I - a B| / (a |B|)`` is at
    most ``distortion``.

    Parameters
    ----------
    frame, background : ndarray, shape (..., 3), float32
    darkening : (float, float)
    distortion : float
    """
    def dot(x, y):   # over the colour axis, written out: numpy's reduction over an axis of 3 is slow
        return x[..., 0] * y[..., 0] + x[..., 1] * y[..., 1] + x[..., 2] * y[..., 2]

    bb = np.maximum(dot(background, background), 1.0)
    a = dot(frame, background) / bb
    # |I - a B|^2 = |I|^2 - a^2 |B|^2, a being I's projection on B
    e = np.sqrt(np.maximum(dot(frame, frame) - a * a * bb, 0.0) / bb) / np.maximum(a, 1e-3)
    return (a >= darkening[0]) & (a <= darkening[1]) & (e <= distortion)


def _deviation(frame, background):
    """|frame - background|, the largest over colour channels, (H, W) uint8."""
    d = cv2.absdiff(frame, background)
    return d if d.ndim == 2 else np.maximum(np.maximum(d[..., 0], d[..., 1]), d[..., 2])
