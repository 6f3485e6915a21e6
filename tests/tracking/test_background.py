"""The static background: the median, and the colour that stays where the walker covers a pixel most of the time."""

import numpy as np

from cyclic_motion.tracking.background import MIN_TOLERANCE, static_background, texture_follows
from cyclic_motion.tracking.foreground import SHADOW_DARKENING, SHADOW_DISTORTION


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


def _shadowed_clip(n=40, seed=2):
    """A noisy textured colour background (H, W, 3) and frames in which:

    * rows 30-40 lie in the walker's cast shadow (the background darkened to 0.6, its colour kept) in
      the first 75 % of the frames and are lit after: a long shadow over the same floor, which makes
      the median and the mode the floor in shadow;
    * rows 5-10 are darkened to 0.6 in every frame (a static object's shadow: the scene's own);
    * rows 15-20 show a brighter colour of the same hue (1.4x) in 10 % of the frames (too few to be
      the lit floor), and rows 22-27 a brighter colour of the same hue that changes from frame to
      frame in 40 % of them (a walker's clothes: the lit frames do not agree on one colour);
    * rows 46-54, a grey floor whose brightness varies from pixel to pixel, are covered in 30 % of
      the frames by one plain grey brighter than every pixel of it by 1/0.85-1/0.55 (a head-on
      walker's trousers over a darker floor: each pixel passes the lit test and the frames agree,
      but the region shows none of the floor's texture).
    """
    rng = np.random.default_rng(seed)
    H, W = 56, 64
    bg = rng.integers(60, 170, (H, W, 3)).astype(np.float32)
    bg[46:55] = rng.uniform(0.55, 0.85, (9, W, 1)) * 120.0
    frames = []
    for t in range(n):
        f = bg + rng.normal(0.0, 1.0, bg.shape)
        if t < 0.75 * n:
            f[30:40] *= 0.6
        f[5:10] *= 0.6
        if t < 0.1 * n:
            f[15:20] *= 1.4
        if t % 5 < 2:
            f[22:27] *= 1.2 + 0.1 * (t % 3)
        if t % 10 < 3:
            f[46:55] = 120.0 + rng.normal(0.0, 1.0, (9, W, 3))
        frames.append(np.clip(f, 0, 255).astype(np.uint8))
    return np.stack(frames), bg


def test_a_cast_shadow_over_the_floor_for_most_of_the_clip_is_not_the_background():
    frames, bg = _shadowed_clip()
    shadow = (SHADOW_DARKENING, SHADOW_DISTORTION)
    plain = static_background(frames)
    out = static_background(frames, shadow=shadow)
    # Without the shadow test the background there is the floor in shadow ...
    assert np.abs(plain[30:40] - 0.6 * bg[30:40]).max() < MIN_TOLERANCE
    # ... with it, the lit floor, up to the noise.
    assert np.abs(out[30:40] - bg[30:40]).max() < MIN_TOLERANCE
    # A shadow in every frame is the scene's; too few bright frames, or bright frames that do not agree
    # on a colour, are not a lit floor: those pixels keep the background of the plain estimate.
    others = np.ones(bg.shape[:2], bool)
    others[30:40] = False
    np.testing.assert_array_equal(out[others], plain[others])
    assert np.abs(out[5:10] - 0.6 * bg[5:10]).max() < MIN_TOLERANCE


def test_a_region_of_lit_colour_without_the_floor_s_texture_keeps_the_background():
    frames, bg = _shadowed_clip()
    plain = static_background(frames)
    out = static_background(frames, shadow=(SHADOW_DARKENING, SHADOW_DISTORTION))
    # every pixel of the trousers' rows passes the lit test on its own (brighter, the same grey, in
    # 30 % of the frames, which agree) ...
    ratio = bg[46:55, :, 0] / 120.0
    assert ratio.min() >= SHADOW_DARKENING[0] and ratio.max() <= SHADOW_DARKENING[1]
    # ... but the region is plain where the floor is textured: the floor stays the background
    np.testing.assert_array_equal(out[46:55], plain[46:55])
    assert np.abs(out[46:55] - bg[46:55]).max() < MIN_TOLERANCE


def test_texture_follows_tells_the_lit_floor_from_something_in_front_of_it():
    rng = np.random.default_rng(5)
    background = rng.uniform(40.0, 120.0, (40, 60, 3)).astype(np.float32)
    image = background.copy()
    labels = np.zeros((40, 60), np.int32)
    image[2:12, 2:30] = background[2:12, 2:30] / 0.7                  # 1: the floor, lit
    labels[2:12, 2:30] = 1
    image[20:30, 2:30] = 150.0 + rng.normal(0.0, 1.0, (10, 28, 3))    # 2: a plain object
    labels[20:30, 2:30] = 2
    image[2:12, 40:58] = rng.uniform(40.0, 200.0, (10, 18, 3))        # 3: an object with its own texture
    labels[2:12, 40:58] = 3
    image[20:24, 40:44] = background[20:24, 40:44] / 0.7              # 4: lit, but 2 x 2 interior pixels
    labels[20:24, 40:44] = 4
    np.testing.assert_array_equal(texture_follows(image, background, labels, 5), [False, True, False, False, False])


def test_grey_samples_are_left_to_the_median_and_mode():
    frames, bg = _shadowed_clip(seed=3)
    grey = frames[..., 1]
    np.testing.assert_array_equal(static_background(grey, shadow=(SHADOW_DARKENING, SHADOW_DISTORTION)),
                                  static_background(grey))
