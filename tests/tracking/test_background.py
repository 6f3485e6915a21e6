"""The static background: the median, and the colour that stays where the walker covers a pixel most of the time."""

import numpy as np

from cyclic_motion.tracking.background import MIN_TOLERANCE, static_background


def _clip(n=40, seed=0):
    """A noisy textured background; a textured walker block over rows 20-35 in 70 % of the frames
    (a walker coming towards the camera covers the pixels below their first feet that long), and a
    block crossing the view (covering each pixel in a few frames). Returns frames (n, H, W, 3), the
    background and the long-covered region."""
    rng = np.random.default_rng(seed)
    H, W = 48, 64
    bg = rng.integers(40, 220, (H, W, 3)).astype(np.float32)
    long_cover = np.zeros((H, W), bool)
    long_cover[20:35, 10:20] = True
    frames = []
    for t in range(n):
        f = bg + rng.normal(0.0, 1.0, bg.shape)
        if t >= 0.3 * n:                       # the walker's legs: many colours, moving texture
            f[long_cover] = rng.integers(0, 255, (long_cover.sum(), 3))
        x = 2 + t
        f[5:15, x:x + 6] = (30, 200, 90)       # a walker crossing
        frames.append(np.clip(f, 0, 255).astype(np.uint8))
    return np.stack(frames), bg, long_cover


def test_the_median_where_the_walker_passes_and_the_staying_colour_where_it_stays():
    frames, bg, long_cover = _clip()
    median = np.median(frames, axis=0)
    out = static_background(frames)
    assert out.shape == bg.shape and out.dtype == np.float32
    err = np.abs(out - bg).max(axis=2)
    assert np.abs(median - bg).max(axis=2)[long_cover].mean() > 15     # the median is off there
    # The background is recovered, up to the tolerance the mode reads frames as the same colour with.
    assert err[long_cover].mean() < 3 and err[long_cover].max() < MIN_TOLERANCE + 3
    assert err[~long_cover].max() < 6                                    # and kept elsewhere
    np.testing.assert_array_equal(out[~long_cover], median[~long_cover].astype(np.float32))


def test_grey_frames_too():
    frames, bg, long_cover = _clip(seed=1)
    grey = frames[..., 1]
    out = static_background(grey)
    assert out.shape == grey.shape[1:] and np.abs(out - bg[..., 1])[long_cover].max() < MIN_TOLERANCE
