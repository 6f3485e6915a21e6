"""Frame source: movie and image sequence, sizes, pyramid, bad input."""

import cv2
import numpy as np
import pytest

from cyclic_motion.core.errors import TrackingError
from cyclic_motion.tracking.frames import read_frames, scale_intrinsics


def test_movie_frames_are_grey_float_in_unit_range(footage_dir):
    frames = read_frames(footage_dir, n_frames=5)
    assert frames.shape == (5, 240, 320) and frames.dtype == np.float32
    assert 0.0 <= frames.min() and frames.max() <= 1.0 and frames.std() > 0.05


def test_image_sequence_matches_movie(footage_dir, tmp_path):
    movie, colour = read_frames(footage_dir / "footage.mp4", n_frames=3, colour=True)
    for k, img in enumerate(colour):
        cv2.imwrite(str(tmp_path / f"frame_{k + 1:04d}.png"), img)
    seq = read_frames(tmp_path)
    assert seq.shape == movie.shape
    np.testing.assert_allclose(seq, movie, atol=1.0 / 255 + 1e-6)


def test_pyramid_halves_and_intrinsics_follow(footage_dir):
    full = read_frames(footage_dir, n_frames=1)
    half = read_frames(footage_dir, n_frames=1, pyramid=1)
    assert half.shape == (1, 120, 160)
    K = np.array([[400.0, 0, 159.5], [0, 400.0, 119.5], [0, 0, 1]])
    K2 = scale_intrinsics(K, 1)
    # The image centre (159.5, 119.5) maps to the reduced image's centre (79.5, 59.5).
    assert np.allclose(K2[:2, 2], [79.5, 59.5]) and np.isclose(K2[0, 0], 200.0)
    assert abs(float(full.mean()) - float(half.mean())) < 0.01


def test_bad_inputs_name_the_file(tmp_path, footage_dir):
    with pytest.raises(TrackingError, match="no such"):
        read_frames(tmp_path / "missing.mp4")
    empty = tmp_path / "empty.mp4"
    empty.write_bytes(b"")
    with pytest.raises(TrackingError, match="empty.mp4"):
        read_frames(empty)
    (tmp_path / "d").mkdir()
    with pytest.raises(TrackingError, match="holds no"):
        read_frames(tmp_path / "d")
    with pytest.raises(TrackingError, match="frame 0: frame is 320x240"):
        read_frames(footage_dir, n_frames=2, expected_size=(640, 480))
    with pytest.raises(TrackingError, match="positive"):
        read_frames(footage_dir, n_frames=0)


def test_frame_source_streams_with_a_bounded_background_sample():
    from cyclic_motion.tracking.frames import BACKGROUND_FRAMES, WINDOW, FrameSource

    # Frame k is filled with k mod 256 in its first row: each frame is identifiable.
    F = 2 * BACKGROUND_FRAMES + 37
    images = np.zeros((F, 8, 10, 3), np.uint8)
    images[:, 0] = (np.arange(F) % 256)[:, None, None]
    src = FrameSource(images)
    assert len(src) == F and src.size == (10, 8) and src.shape == (F, 8, 10)
    sample = src.background_sample()
    picked = sample[:, 0, 0, 0].astype(int)
    expected = np.round(np.linspace(0, F - 1, BACKGROUND_FRAMES)).astype(int) % 256
    assert len(sample) == BACKGROUND_FRAMES and np.array_equal(picked, expected)
    for t in (0, 1, 2, 200, 201, 5):
        assert src.colour(t)[0, 0, 0] == t % 256 and src[t][0, 0] == pytest.approx((t % 256) / 255.0)
        assert len(src._cache) <= WINDOW


def test_movie_frames_read_again_in_order_equal_the_first_pass(footage_dir):
    from cyclic_motion.tracking.frames import FrameSource

    src = FrameSource(footage_dir, n_frames=12)
    first = [src[t].copy() for t in range(12)]
    again = [src[t] for t in range(12)]          # the overlay's pass: the movie is decoded again
    assert all(np.array_equal(a, b) for a, b in zip(first, again))
    np.testing.assert_array_equal(np.stack(first), read_frames(footage_dir, n_frames=12))


def test_an_undecodable_image_in_a_sequence_is_named(tmp_path, footage_dir):
    _, colour = read_frames(footage_dir, n_frames=2, colour=True)
    cv2.imwrite(str(tmp_path / "frame_0001.png"), colour[0])
    (tmp_path / "frame_0002.png").write_bytes(b"not a png")
    with pytest.raises(TrackingError, match="frame_0002.png: cannot be decoded"):
        read_frames(tmp_path)


def test_a_movie_read_behind_the_decoder_seeks_to_the_same_frame(footage_dir):
    """A re-find reads ahead; the tracker's next frame, behind the decoder, comes from a seek, not from frame 0."""
    from cyclic_motion.tracking.frames import WINDOW, FrameSource

    sequential = read_frames(footage_dir, n_frames=40)        # every frame decoded in order
    src = FrameSource(footage_dir, n_frames=40)
    for t in range(30):                                       # the search reads ahead to frame 29
        src[t]
    assert 10 < 30 - WINDOW                                   # frame 10 has left the cache
    for t in (10, 11, 12, 25, 3):                             # behind the decoder, on in order, behind again
        np.testing.assert_array_equal(src[t], sequential[t])
    assert src.seeks == 2 and src.rewinds == 0                # 10 and 3 by seeks; 11, 12, 25 read on


def test_a_seek_that_misses_its_frame_decodes_from_the_start(footage_dir):
    """Where the image after a seek is not the frame's (its first-pass checksum differs), the decoder starts over."""
    from cyclic_motion.tracking.frames import FrameSource

    sequential = read_frames(footage_dir, n_frames=30)
    src = FrameSource(footage_dir, n_frames=30)
    for t in range(25):
        src[t]
    src._sums[8] ^= 1                                         # as if the seek had landed elsewhere
    np.testing.assert_array_equal(src[8], sequential[8])
    assert src.seeks == 0 and src.rewinds == 1
    np.testing.assert_array_equal(src[9], sequential[9])
