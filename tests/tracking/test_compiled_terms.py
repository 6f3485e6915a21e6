"""The compiled appearance term and the foreground's difference image equal their numpy definitions on random inputs."""

import numpy as np

from cyclic_motion.tracking.foreground import ForegroundModel
from cyclic_motion.tracking.likelihood import ImageLikelihood, adjacency
from cyclic_motion.core.body import LIMB_SPECS


def _likelihood():
    names = [spec.name for spec in LIMB_SPECS]
    radii = np.linspace(0.03, 0.15, 2 * len(names)).reshape(len(names), 2)
    K = np.array([[800.0, 0, 320], [0, 800.0, 240], [0, 0, 1]])
    return ImageLikelihood(K, (640, 480), radii, adjacency(names), sigma0=0.07, sigma_slope=1.3, min_points=3)


def test_compiled_log_likelihood_equals_eq5_in_numpy():
    lik = _likelihood()
    rng = np.random.default_rng(7)
    L, S, n = lik.radii.shape[0], 30, 300
    # Limb axes about 6 m in front of the camera at every orientation, some of them end-on (cos a ~ 0).
    start = np.array([0.0, 0.0, 6.0])[None, :, None] + 0.4 * rng.standard_normal((L, 3, n))
    direction = rng.standard_normal((L, 3, n))
    direction[:, :, :10] = np.array([0.0, 0.0, 1.0])[None, :, None] * start[:, 2:3, :10]   # along the line of sight
    axes = np.stack([start, start + 0.3 * direction], axis=1).astype(np.float32)          # (L, 2, 3, n)
    now = rng.random((L, S, n)).astype(np.float32)
    prev = (now + 0.1 * rng.standard_normal((L, S, n))).astype(np.float32)
    now_vis, prev_vis = rng.random((L, S, n)) < 0.6, rng.random((L, S, n)) < 0.6
    now_vis[:, 2:, :20] = False                     # too few points: occluded by count
    residual = lik.residual(now, now_vis, prev, prev_vis)
    ref, ref_occ = lik.log_likelihood(now, now_vis, prev, prev_vis, axes)
    got, got_occ = lik.weigh(axes, residual)
    np.testing.assert_array_equal(got_occ, ref_occ)
    assert ref_occ[:, :20].all() and 0.05 < ref_occ.mean() < 0.9      # both branches are exercised
    # float32 noise: numpy's and the compiler's float32 logarithms may differ in the last bit.
    np.testing.assert_allclose(got, ref, rtol=1e-6, atol=1e-6)
    assert np.ptp(ref) > 1.0


def test_difference_image_is_the_largest_channel_difference():
    rng = np.random.default_rng(2)

    class Source:
        def __init__(self, frames):
            self.frames = frames

        def background_sample(self):
            return self.frames

    for frames in (rng.integers(0, 256, (5, 24, 32, 3), dtype=np.uint8),            # colour
                   rng.integers(0, 256, (5, 24, 32), dtype=np.uint8)):             # grey
        fg = ForegroundModel(Source(frames), shadows=False)
        frame = frames[3]
        want = np.abs(frame.astype(np.float32) - fg.background)
        want = want.max(axis=2) if want.ndim == 3 else want
        np.testing.assert_array_equal(fg._difference(frame), want / 255.0)
        assert 0 < fg._difference(frame).mean() < 1
