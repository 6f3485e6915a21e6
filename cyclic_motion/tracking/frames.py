"""Footage frames through OpenCV: a movie file, a directory of images, or frames in memory.

Frames are greyscale float32 in [0, 1] (the likelihood compares intensities;
colour adds little for the cost of three channels), optionally reduced by
``pyramid`` levels of :func:`cv2.pyrDown` (each halves the size; the camera
must be scaled with :func:`scale_intrinsics`) and smoothed by a Gaussian of
``blur`` pixels, which widens the likelihood's basin beyond the texture's
finest detail; and colour (uint8 BGR, reduced, not blurred) for the
foreground's background model.

The tracker reads a clip through a :class:`FrameSource`: one pass at the start
counts and checks the frames and keeps a bounded sample for the background
(:data:`BACKGROUND_FRAMES`); tracking then decodes frame by frame and keeps only
the last few, so memory does not grow with the clip's length. A read behind
the decoder (a re-find's search has read ahead) seeks the movie to the
frame and checks the decoded image against the first pass's checksum of
that frame, decoding from the start only where the seek missed.
:func:`read_frames` reads every frame into arrays (tests, small clips).
"""

import collections
import os
import threading
import zlib

import cv2
import numpy as np

from ..core.errors import TrackingError

#: At most this many frames, evenly spaced over the clip, make the background sample.
BACKGROUND_FRAMES = 150
#: Decoded frames kept for reading again (the tracker reads frames t - 1 and t).
WINDOW = 3

#: Image file suffixes read from a frame directory.
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".tif", ".tiff", ".bmp", ".exr")


def _find_source(path):
    """Movie file or sorted list of image files for ``path`` (a file, a frame dir or a footage dir)."""
    path = os.fspath(path)
    if os.path.isfile(path):
        return path
    if not os.path.isdir(path):
        raise TrackingError(f"{path}: no such video file or directory")
    movie = os.path.join(path, "footage.mp4")
    if os.path.isfile(movie):
        return movie
    frames = os.path.join(path, "frames")
    directory = frames if os.path.isdir(frames) else path
    images = sorted(f for f in os.listdir(directory) if f.lower().endswith(IMAGE_SUFFIXES))
    if not images:
        raise TrackingError(f"{path}: holds no footage.mp4, frames/ or image files")
    return [os.path.join(directory, f) for f in images]


def _prepare(grey8, pyramid, blur):
    img = grey8.astype(np.float32) / 255.0
    for _ in range(pyramid):
        img = cv2.pyrDown(img)
    if blur > 0:
        img = cv2.GaussianBlur(img, (0, 0), blur)
    return img


def read_frames(path, n_frames=None, pyramid=0, blur=0.0, expected_size=None, colour=False):
    """Read footage frames as greyscale float32 images.

    Parameters
    ----------
    path : str or os.PathLike
        A movie file, a directory of images, or a footage directory holding
        ``footage.mp4`` or ``frames/``.
    n_frames : int, optional
        Read at most this many frames (all by default).
    pyramid : int
        Pyramid levels to reduce by (0: full resolution).
    blur : float
        Gaussian smoothing sigma in (reduced) pixels; 0 for none.
    expected_size : tuple of int, optional
        (width, height) every full-resolution frame must have (the camera's).
    colour : bool
        Also return the colour frames (uint8 BGR, reduced but not blurred),
        for background subtraction.

    Returns
    -------
    ndarray, shape (F, H', W'), float32
        Intensities in [0, 1].
    colour : ndarray, shape (F, H', W', 3), uint8
        Only with ``colour=True``.

    Raises
    ------
    TrackingError
        Missing, unreadable or empty footage, or a frame of another size,
        naming the file and the frame.
    """
    src = FrameSource(path, n_frames, pyramid, blur, expected_size)
    grey = np.stack([src[t] for t in range(len(src))])
    return (grey, np.stack([src.colour(t) for t in range(len(src))])) if colour else grey


def _frame(img, where, pyramid, blur, expected_size):
    """One decoded image as (grey float32 in [0, 1], reduced and blurred; colour uint8 BGR, reduced)."""
    if img is None:
        raise TrackingError(f"{where}: cannot be decoded as an image")
    if img.dtype != np.uint8:
        img = np.clip(img.astype(np.float32) * (255.0 / max(float(np.iinfo(img.dtype).max), 1.0)
                                                  if img.dtype.kind in "ui" else 255.0), 0, 255).astype(np.uint8)
    if img.ndim == 2:
        img = cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
    elif img.shape[2] == 4:
        img = cv2.cvtColor(img, cv2.COLOR_BGRA2BGR)
    h, w = img.shape[:2]
    if expected_size is not None and (w, h) != tuple(expected_size):
        raise TrackingError(f"{where}: frame is {w}x{h}, the camera's resolution is "
                            f"{expected_size[0]}x{expected_size[1]}")
    grey = _prepare(cv2.cvtColor(img, cv2.COLOR_BGR2GRAY), pyramid, blur)
    for _ in range(pyramid):
        img = cv2.pyrDown(img)
    return grey, img


def scale_intrinsics(K, pyramid):
    """Intrinsics of an image reduced by ``pyramid`` pyrDown levels.

    Pixel centres at integer coordinates: ``u' = (u + 0.5) / 2 - 0.5`` per level.

    Parameters
    ----------
    K : ndarray, shape (3, 3)
    pyramid : int

    Returns
    -------
    ndarray, shape (3, 3)
    """
    K = np.array(K, dtype=np.float64)
    for _ in range(pyramid):
        K[:2, :2] /= 2.0
        K[:2, 2] = (K[:2, 2] + 0.5) / 2.0 - 0.5
    return K


class FrameSource:
    """The frames of a clip, decoded on demand in order: bounded memory whatever its length.

    Parameters
    ----------
    path : str or os.PathLike, or ndarray
        A movie file, a directory of images, a footage directory holding
        ``footage.mp4`` or ``frames/``, or the frames themselves, shape
        (F, H, W, 3) BGR or (F, H, W), uint8 (or float in [0, 1]).
    n_frames : int, optional
        Read at most this many frames.
    pyramid, blur, expected_size
        As for :func:`read_frames`.

    Attributes
    ----------
    size : tuple of int
        (width, height) of the working frames.
    source : str
        For messages.

    Raises
    ------
    TrackingError
        Missing, unreadable or empty footage, or a frame of another size
        (found in the first pass, naming the file and the frame).
    """

    def __init__(self, path, n_frames=None, pyramid=0, blur=0.0, expected_size=None):
        if n_frames is not None and n_frames <= 0:
            raise TrackingError(f"number of frames must be positive, got {n_frames}")
        self.pyramid, self.blur, self.expected_size = int(pyramid), float(blur), expected_size
        self._array = None
        if isinstance(path, np.ndarray):
            images = np.asarray(path)
            if images.ndim not in (3, 4) or len(images) == 0:
                raise TrackingError(f"frames must be an array of shape (F, H, W[, 3]), got {images.shape}")
            if images.dtype.kind == "f":
                if not np.isfinite(images).all():
                    raise TrackingError("frames hold non-finite values")
                images = np.clip(images * 255.0 + 0.5, 0, 255).astype(np.uint8)
            self._array = images[:n_frames]
            self.source, self._files = "frames", None
        else:
            found = _find_source(path)
            self.source = found if isinstance(found, str) else os.fspath(path)
            self._files = None if isinstance(found, str) else found[:n_frames]
            self._movie = found if isinstance(found, str) else None
        self._limit = n_frames
        self._cache = collections.OrderedDict()
        self._lock = threading.Lock()   # the weighing threads read frames too
        self._cap, self._next = None, 0
        self._sums = []            # a movie's frames' checksums from the first pass (the seeks' check)
        self.seeks = self.rewinds = 0   # reads behind the decoder: by a seek, from frame 0
        self._count, self._sample = self._scan()

    # ------------------------------------------------------------------ reading
    def _where(self, t):
        if self._array is not None:
            return f"frame {t}"
        return self._files[t] if self._files is not None else f"{self.source}, frame {t}"

    def _raw(self, t):
        """Decoded image ``t`` (BGR or grey, any dtype) or None past the end; sequential for a movie."""
        if self._array is not None:
            return self._array[t] if t < len(self._array) else None
        if self._files is not None:
            if t >= len(self._files):
                return None
            img = cv2.imread(self._files[t], cv2.IMREAD_UNCHANGED)
            return _MISSING if img is None else img
        if (self._cap is None or t < self._next) and 0 < t < len(self._sums):
            if self._cap is None:
                self._open()
            img = self._seek(t)
            if img is not None:
                return img
        if self._cap is None or t < self._next:
            self._open()
            if t > 0 and self._sums:
                self.rewinds += 1
        img = None
        while self._next <= t:
            ok, img = self._cap.read()
            if not ok:
                return None
            self._next += 1
        return img

    def _open(self):
        self._close()
        self._cap = cv2.VideoCapture(self._movie)
        if not self._cap.isOpened():
            self._close()
            raise TrackingError(f"{self._movie}: cannot be opened as a video")
        self._next = 0

    def _seek(self, t):
        """Movie frame ``t`` by a seek, or None where the decoder did not land on it.

        The image read after the seek must have the first pass's checksum of
        frame ``t`` (a seek lands on a key frame and decodes forward; with some
        files and backends it does not reach the frame asked for).
        """
        ok = self._cap.set(cv2.CAP_PROP_POS_FRAMES, t)
        if ok:
            ok, img = self._cap.read()
        if not ok or _checksum(img) != self._sums[t]:
            self._close()            # the decoder's position is unknown: the caller decodes from the start
            return None
        self._next = t + 1
        self.seeks += 1
        return img

    def _close(self):
        if self._cap is not None:
            self._cap.release()
            self._cap = None

    def _scan(self):
        """Count and check every frame; keep the background sample. Returns (count, sample colour frames)."""
        estimate = (len(self._array) if self._array is not None else len(self._files) if self._files is not None
                    else self._movie_length())
        if self._limit is not None:
            estimate = min(estimate, self._limit)
        keep = set(np.round(np.linspace(0, max(estimate - 1, 0), min(estimate, BACKGROUND_FRAMES))).astype(int)
                   .tolist()) if estimate > 0 else set()
        sample, t = [], 0
        try:
            while self._limit is None or t < self._limit:
                img = self._raw(t)
                if img is None:
                    break
                grey, colour = _frame(None if img is _MISSING else img, self._where(t), self.pyramid, self.blur,
                                      self.expected_size)
                if t in keep:
                    sample.append(colour)
                if self._array is None and self._files is None:
                    self._sums.append(_checksum(img))
                self._remember(t, grey, colour)
                t += 1
        finally:
            self._close()
        if t == 0:
            raise TrackingError(f"{self.source}: no frame could be read (empty or unreadable video)")
        return t, sample

    def _movie_length(self):
        cap = cv2.VideoCapture(self._movie)
        try:
            if not cap.isOpened():
                raise TrackingError(f"{self._movie}: cannot be opened as a video")
            return max(int(cap.get(cv2.CAP_PROP_FRAME_COUNT)), 0)
        finally:
            cap.release()

    def _remember(self, t, grey, colour):
        self._cache[t] = (grey, colour)
        self._cache.move_to_end(t)
        while len(self._cache) > WINDOW:
            self._cache.popitem(last=False)

    def _get(self, t):
        if not 0 <= t < self._count:
            raise IndexError(f"frame {t} of {self._count}")
        with self._lock:
            hit = self._cache.get(t)
            if hit is None:
                img = self._raw(t)
                if img is None or img is _MISSING:
                    raise TrackingError(f"{self._where(t)}: could not be read again")
                hit = _frame(img, self._where(t), self.pyramid, self.blur, self.expected_size)
                self._remember(t, *hit)
            return hit

    # ------------------------------------------------------------------ public
    def __len__(self):
        return self._count

    def __getitem__(self, t):
        """Greyscale frame ``t``, (H, W) float32 in [0, 1]."""
        return self._get(int(t))[0]

    def colour(self, t):
        """Colour frame ``t``, (H, W, 3) uint8 BGR."""
        return self._get(int(t))[1]

    @property
    def size(self):
        h, w = self[0].shape
        return w, h

    @property
    def shape(self):
        """(F, H, W) of the greyscale frames."""
        w, h = self.size
        return self._count, h, w

    def background_sample(self):
        """At most :data:`BACKGROUND_FRAMES` colour frames evenly spaced over the clip, (n, H, W, 3) uint8."""
        return np.stack(self._sample)

    def close(self):
        """Release the movie (it is opened again when a frame is read)."""
        self._close()


#: A frame file that could not be decoded (a movie's end is None).
_MISSING = object()


def _checksum(img):
    """CRC-32 of a decoded image's bytes: which frame a seek landed on."""
    return zlib.crc32(np.ascontiguousarray(img).data)
