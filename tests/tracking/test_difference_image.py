"""The foreground's per-pixel work (difference image, shadow colour, flagged components) equals its numpy definition."""

import numpy as np

from cyclic_motion.tracking.foreground import ForegroundModel


class Source:
    """Frames whose background sample is all of them."""

    def __init__(self, frames):
        self.frames = frames

    def background_sample(self):
        return self.frames


def test_difference_image_is_the_largest_channel_difference():
    rng = np.random.default_rng(2)
    for frames in (rng.integers(0, 256, (5, 24, 32, 3), dtype=np.uint8),            # colour
                   rng.integers(0, 256, (5, 24, 32), dtype=np.uint8)):             # grey
        fg = ForegroundModel(Source(frames), shadows=False)
        frame = frames[3]
        want = np.abs(frame.astype(np.float32) - fg.background)
        want = want.max(axis=2) if want.ndim == 3 else want
        np.testing.assert_array_equal(fg._difference(frame), want / 255.0)
        assert 0 < fg._difference(frame).mean() < 1


def test_the_compiled_pixel_tests_equal_their_numpy_definition():
    # differs() of a colour uint8 frame is one compiled pass; on random frames and backgrounds, with
    # pixels placed at the shadow test's bounds, it gives the numpy definition's booleans exactly.
    rng = np.random.default_rng(3)

    frames = rng.integers(0, 256, (5, 60, 80, 3), dtype=np.uint8)
    fg = ForegroundModel(Source(frames), shadows=True)
    fg.background = (fg.background + rng.uniform(-0.5, 0.5, fg.background.shape)).astype(np.float32)
    frame = frames[2].copy()
    # A third of the pixels the background darkened by 0.45-0.95, with a little colour noise: the
    # brightness and distortion bounds are crossed on both sides.
    dark = rng.random(frame.shape[:2]) < 0.3
    factor = rng.uniform(0.45, 0.95, frame.shape[:2])[..., None]
    shaded = np.clip(fg.background * factor + rng.normal(0, 3, frame.shape), 0, 255).round().astype(np.uint8)
    frame[dark] = shaded[dark]
    fg.threshold = 0.08                     # random frames' own threshold takes nearly nothing
    for shadows in (True, False):
        fg.shadows = shadows
        differs, shadow = fg.differs(frame)
        want = fg._difference(frame) > fg.threshold
        np.testing.assert_array_equal(differs, want)
        np.testing.assert_array_equal(shadow, fg.shadow(frame, want) if shadows else np.zeros_like(want))
    fg.shadows = True
    differs, shadow = fg.differs(frame)
    # Both tests take some pixels and leave others (the comparison above is not vacuous).
    assert 0.05 < differs.mean() < 0.95 and 0.05 < shadow[dark].mean() < 0.95 and not shadow[~differs].any()


def test_flagged_components_are_numpys_gather():
    import cv2

    from cyclic_motion.tracking.foreground import _flagged

    rng = np.random.default_rng(4)
    mask = (rng.random((48, 64)) < 0.3).astype(np.uint8)
    n, labels, _, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    flags = rng.random(n) < 0.5
    got = _flagged(labels, flags)
    assert n > 20 and got.any() and not got.all()
    np.testing.assert_array_equal(got, flags[labels])
