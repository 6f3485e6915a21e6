"""overlay.mp4: the posterior-mean body drawn over the footage.

Each limb of the estimate is drawn as its projected axis, as wide as the limb
(twice its mean radius over the depth), farthest limbs first, blended at 50 %
so the footage stays visible; the frame index and the particles' spread are
written in a corner.
"""

import cv2
import numpy as np

from ..core.errors import TrackingError


def _colours(n):
    hues = (np.arange(n) * 0.618034 % 1.0 * 180).astype(np.uint8)
    hsv = np.stack([hues, np.full(n, 200, np.uint8), np.full(n, 255, np.uint8)], axis=1)[None]
    return [tuple(int(c) for c in bgr) for bgr in cv2.cvtColor(hsv, cv2.COLOR_HSV2BGR)[0]]


def draw_frame(image, axes, radii, K, text=""):
    """One overlay frame.

    Parameters
    ----------
    image : ndarray, shape (H, W, 3), uint8
    axes : ndarray, shape (L, 2, 3)
        Limb axis ends in camera coordinates.
    radii : ndarray, shape (L, 2)
        Metres.
    K : ndarray, shape (3, 3)
    text : str

    Returns
    -------
    ndarray, shape (H, W, 3), uint8
    """
    layer = image.copy()
    colours = _colours(len(axes))
    order = np.argsort(-axes[:, :, 2].mean(axis=1))
    for j in order:
        z = axes[j, :, 2]
        if np.any(z <= 1e-3):
            continue
        px = (axes[j] @ K.T)[:, :2] / z[:, None]
        width = max(1, int(round(2 * radii[j].mean() * K[0, 0] / z.mean())))
        p0, p1 = (tuple(int(round(v)) for v in p) for p in px)
        cv2.line(layer, p0, p1, colours[j], width, cv2.LINE_AA)
    out = cv2.addWeighted(image, 0.5, layer, 0.5, 0.0)
    if text:
        cv2.putText(out, text, (8, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1, cv2.LINE_AA)
    return out


def write_overlay(path, frames, result, K, fps):
    """Write overlay.mp4 (MPEG-4 part 2 through OpenCV).

    Parameters
    ----------
    path : str
    frames : FrameSource
        The footage (its colour frames, read in order).
    result : dict
        From :class:`~cyclic_motion.tracking.engine.Tracker` (``limb_axes``,
        ``limb_radii``, ``spread``).
    K : ndarray, shape (3, 3)
        Intrinsics at the frames' resolution.
    fps : float

    Raises
    ------
    TrackingError
        If OpenCV cannot open a writer.
    """
    F, h, w = frames.shape
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), float(fps), (w, h))
    if not writer.isOpened():
        raise TrackingError(f"{path}: OpenCV cannot write an MP4 video here")
    try:
        for t in range(min(F, len(result["limb_axes"]))):
            text = f"frame {t}  spread {result['spread'][t] * 1000:.0f} mm"
            writer.write(draw_frame(frames.colour(t), result["limb_axes"][t], result["limb_radii"], K, text))
    finally:
        writer.release()
