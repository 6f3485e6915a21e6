"""The foreground: the walker against a median background, cast shadows taken for background."""

import cv2
import numpy as np

from cyclic_motion.tracking.background import darkened, texture_correlation
from cyclic_motion.tracking.foreground import SHADOW_DARKENING, SHADOW_DISTORTION, ForegroundModel, cast_shadow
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


def test_shadow_coloured_parts_of_the_walker_stay_and_a_shadow_on_a_wall_goes():
    # The walker's clothes hold a patch coloured as the background darkened (a fold), well above the
    # floor and enclosed by the walker, and its sole's edge two such pixels; a shadow falls on a wall
    # above the floor, away from the walker. The first two are the walker's, the third is shadow.
    rng = np.random.default_rng(3)
    H, W, n = 60, 90, 30
    bg = rng.integers(60, 200, (H, W, 3)).astype(np.float32)
    frames, walker, fold, wall = [], [], [], []
    for t in range(n):
        f = bg.copy()
        x = 5 + 2 * t
        w_mask = np.zeros((H, W), bool)
        w_mask[10:50, x:x + 12] = True
        f[w_mask] = (30, 200, 90)
        fold_mask = np.zeros((H, W), bool)
        fold_mask[22:28, x + 3:x + 8] = True
        fold_mask[49, x + 5:x + 7] = True                  # the sole's edge
        f[fold_mask] = 0.7 * bg[fold_mask]
        wall_mask = np.zeros((H, W), bool)
        wall_mask[3:9, (x + 40) % 70:(x + 40) % 70 + 15] = True
        f[wall_mask] *= 0.7
        frames.append(np.clip(f, 0, 255).astype(np.uint8))
        walker.append(w_mask)
        fold.append(fold_mask)
        wall.append(wall_mask)
    fg = ForegroundModel(FrameSource(np.stack(frames)), shadows=True)
    for t in (5, 15, 25):
        keep = fg.mask(t)
        assert keep[walker[t]].mean() > 0.97 and keep[fold[t]].all()
        assert keep[wall[t]].mean() < 0.1
        assert fg.bottom(t) == 49.5                           # the sole's row is the walker's


def test_a_shadow_coloured_hem_between_the_leg_and_its_shoe_stays():
    # A leg ends in a hem coloured as the floor darkened, in the floor band at the feet, then a
    # small shoe below it; the walker's cast shadow lies on the floor beside. Taken for shadow, the
    # hem would cut the shoe off and the shoe, a small piece, would be dropped from the foreground.
    H, W = 120, 160
    fg, shadow = np.zeros((H, W), bool), np.zeros((H, W), bool)
    fg[10:104, 20:40] = True                                  # body and leg
    fg[104:108, 22:34] = shadow[104:108, 22:34] = True        # the hem
    fg[108:111, 22:34] = True                                 # the shoe, the walker's lowest rows
    fg[106:111, 42:70] = shadow[106:111, 42:70] = True        # the cast shadow beside the feet
    cast = cast_shadow(fg, shadow)
    assert not cast[104:108, 22:34].any() and cast[106:111, 42:70].all()
    # Without the shoe the hem is the walker's lowest rows: taken for shadow (a shadow at the feet).
    fg[108:111, 22:34] = False
    assert cast_shadow(fg, shadow)[104:108, 22:34].all()


def test_trousers_coloured_as_the_floor_darkened_stay_when_their_texture_is_their_own():
    # A walker coming towards the camera: her trousers' lowest part, at her feet, is coloured as the
    # floor darkened (grey over a darker floor of the same hue) but shows its own folds, stripes the
    # smooth floor lacks; her cast shadow beside her is the floor darkened, its texture kept. Both
    # lie in the floor band and reach the walker's lowest row, and nothing lies below them.
    rng = np.random.default_rng(5)
    H, W = 120, 100
    smooth = cv2.GaussianBlur(rng.normal(0.0, 1.0, (H, W)).astype(np.float32), (0, 0), 4.0)
    background = np.clip(120 + 25 * smooth / smooth.std(), 60, 200)[..., None] * np.float32([1.0, 0.9, 1.1])
    frame = background.copy()
    fg = np.zeros((H, W), bool)
    fg[10:100, 20:40] = True
    frame[10:100, 20:40] = (40, 190, 90)                                   # the walker above
    fold = np.where(np.arange(W) // 3 % 2 == 0, 0.55, 0.85).astype(np.float32)[None, :, None]
    trousers, cast = np.zeros((H, W), bool), np.zeros((H, W), bool)
    trousers[100:112, 22:34] = True
    cast[104:112, 42:80] = True
    frame[trousers] = (fold * background)[trousers]
    frame[cast] = 0.7 * background[cast]
    fg |= trousers | cast
    frame = np.clip(frame, 0, 255).astype(np.uint8)
    shadow = darkened(frame.astype(np.float32), background, SHADOW_DARKENING, SHADOW_DISTORTION) & fg
    assert shadow[trousers].all() and shadow[cast].all()                   # both pass the colour test
    labels = np.zeros((H, W), np.int32)
    labels[trousers], labels[cast] = 1, 2
    correlation, interior = texture_correlation(frame, background, labels, 3)
    assert correlation[1] < 0.4 and correlation[2] > 0.99 and interior[1] == 10 * 10
    # Without the frame the trousers are taken for shadow (they reach the feet's rows); with it they stay.
    assert cast_shadow(fg, shadow)[trousers].all()
    taken = cast_shadow(fg, shadow, frame=frame, background=background)
    assert not taken[trousers].any() and taken[cast].all()
    # The same walker crossing the floor: the foreground's lower edge is her trousers'.
    frames = []
    for t in range(30):
        x = 2 * t
        f = background.copy()
        f[10:100, x + 20:x + 40] = (40, 190, 90)
        f[100:112, x + 22:x + 34] = (fold * background)[100:112, x + 22:x + 34]
        frames.append(np.clip(f, 0, 255).astype(np.uint8))
    model = ForegroundModel(FrameSource(np.stack(frames)), shadows=True)
    for t in (5, 15, 25):
        assert model.bottom(t) == 111.5 and model.mask(t)[100:112, 2 * t + 23:2 * t + 33].all()


def test_grey_footage_keeps_its_darker_pixels():
    # Without colour a shadow cannot be told from a dark walker: the test is off for grey footage.
    frames, _, shadow = _clip(colour=False)
    fg = ForegroundModel(FrameSource(frames), shadows=True)
    assert not fg.shadows and fg.mask(10)[shadow[10]].mean() > 0.9


def test_the_focus_keeps_the_walker_and_drops_another_person():
    # A second, taller person stands still-ish (arms waving) far from the walker: unfocused, the
    # foreground's upper edge is that person's head; focused on the walker's box it is the walker's.
    rng = np.random.default_rng(1)
    H, W, n = 60, 120, 30
    bg = rng.integers(60, 200, (H, W, 3)).astype(np.uint8)
    frames = []
    for t in range(n):
        f = bg.copy()
        x = 70 + t
        f[20:50, x:x + 6] = (30, 200, 90)                     # the walker, rows 20-49
        f[4:40, 10:16] = (200, 40, 40)                        # the other person, rows 4-39
        f[4 + t % 3:8 + t % 3, 16:22] = (200, 40, 40)         # waving an arm
        frames.append(f)
    frames = np.stack(frames)
    # The median background would hold the still person; the real background is the empty scene.
    fg = ForegroundModel(FrameSource(np.concatenate([np.repeat(bg[None], 40, axis=0), frames])))
    t = 40 + 12
    assert fg.top(t) == 3.5                                   # the other person's head
    fg2 = ForegroundModel(FrameSource(np.concatenate([np.repeat(bg[None], 40, axis=0), frames])))
    fg2.focus((70.0, 15.0, 95.0, 55.0))                       # about the walker
    assert fg2.top(t) == 19.5 and fg2.bottom(t) == 49.5
    assert not fg2.mask(t)[:, :30].any() and fg2.mask(t)[21:49, 83:87].all()
    fg2.focus((0.0, 0.0, 5.0, 5.0))                           # nothing there: no foreground
    assert fg2[t + 1] is None


def test_a_prefetched_frame_gives_the_same_foreground():
    # prefetch(t) makes the box-free pixel tests ahead (the tracker's weighing thread, while the frame
    # before finishes); the Foreground then made with a focus box is the one made without it.
    frames, _, _ = _clip()
    ahead, plain = ForegroundModel(FrameSource(frames)), ForegroundModel(FrameSource(frames))
    for model in (ahead, plain):
        model.focus((10.0, 5.0, 60.0, 58.0))
    for t in (4, 5, 11):
        ahead.prefetch(t)
        got, want = ahead[t], plain[t]
        assert ahead._ahead[0] == t and got.area > 0
        for a, b in zip(got, want):
            assert np.array_equal(a, b)
    ahead.prefetch(20)                     # another frame's tests are not taken for frame 6's
    for a, b in zip(ahead[6], plain[6]):
        assert np.array_equal(a, b)
