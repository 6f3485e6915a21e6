"""The foreground: the walker against a median background, cast shadows taken for background."""

import numpy as np

from cyclic_motion.tracking.foreground import ForegroundModel
from cyclic_motion.tracking.frames import FrameSource


def _clip(colour=True, n=30, seed=0):
    """A textured background; a walker (a coloured block) crossing it, its shadow (the background
    darkened to 0.7, colour kept) on the floor beside it. Returns frames (n, H, W, 3) and the masks."""
    rng = np.random.default_rng(seed)
    H, W = 60, 80
    bg = rng.integers(60, 200, (H, W, 3)).astype(np.float32)
    if not colour:
        bg[:] = bg[..., :1]
    frames, walker, shadow = [], [], []
    for t in range(n):
        f = bg.copy()
        x = 5 + 2 * t
        w_mask = np.zeros((H, W), bool)
        w_mask[15:45, x:x + 8] = True
        s_mask = np.zeros((H, W), bool)
        s_mask[45:52, x + 8:x + 26] = True
        s_mask &= ~w_mask
        f[s_mask] *= 0.7
        f[w_mask] = (30, 200, 90) if colour else 230
        frames.append(np.clip(f, 0, 255).astype(np.uint8))
        walker.append(w_mask)
        shadow.append(s_mask)
    return np.stack(frames), walker, shadow


def test_a_cast_shadow_is_background_and_the_walker_stays():
    frames, walker, shadow = _clip()
    src = FrameSource(frames)
    with_test, without = ForegroundModel(src, shadows=True), ForegroundModel(src, shadows=False)
    for t in (5, 15, 25):
        keep, plain = with_test.mask(t), without.mask(t)
        assert plain[shadow[t]].mean() > 0.9                 # without the test the shadow is foreground
        assert keep[shadow[t]].mean() < 0.1                  # with it, it is not
        assert keep[walker[t]].mean() > 0.95                 # and the walker is all there
        assert with_test.bottom(t) == without.bottom(t) - 7  # the lower edge is the walker's feet again


def test_grey_footage_keeps_its_darker_pixels():
    # Without colour a shadow cannot be told from a dark walker: the test is off for grey footage.
    frames, _, shadow = _clip(colour=False)
    fg = ForegroundModel(FrameSource(frames), shadows=True)
    assert not fg.shadows and fg.mask(10)[shadow[10]].mean() > 0.9
