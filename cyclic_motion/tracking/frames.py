"""Footage frames through OpenCV: a movie file or a directory of images.

Frames are greyscale float32 in [0, 1] (the likelihood compares intensities;
colour adds little for the cost of three channels), optionally reduced by
``pyramid`` levels of :func:`cv2.pyrDown` (each halves the size; the camera
must be scaled with :func:`scale_intrinsics`) and smoothed by a Gaussian of
``blur`` pixels, which widens the likelihood's basin beyond the texture's
finest detail.
"""

import os

import cv2
import numpy as np

from ..core.errors import TrackingError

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
    source = _find_source(path)
    if n_frames is not None and n_frames <= 0:
        raise TrackingError(f"number of frames must be positive, got {n_frames}")
    out, out_colour = [], []

    def add(img, where):
        grey, bgr = _frame(img, where, pyramid, blur, expected_size)
        out.append(grey)
        if colour:
            out_colour.append(bgr)

    if isinstance(source, str):
        cap = cv2.VideoCapture(source)
        try:
            if not cap.isOpened():
                raise TrackingError(f"{source}: cannot be opened as a video")
            while n_frames is None or len(out) < n_frames:
                ok, img = cap.read()
                if not ok:
                    break
                add(img, f"{source}, frame {len(out)}")
        finally:
            cap.release()
        if not out:
            raise TrackingError(f"{source}: no frame could be read (empty or unreadable video)")
    else:
        for f in source[:n_frames]:
            add(cv2.imread(f, cv2.IMREAD_UNCHANGED), f)
    return (np.stack(out), np.stack(out_colour)) if colour else np.stack(out)


def frames_from_arrays(images, n_frames=None, pyramid=0, blur=0.0, expected_size=None):
    """:func:`read_frames` for frames already in memory (e.g. Blender's or a pipeline's).

    Parameters
    ----------
    images : ndarray, shape (F, H, W, 3) BGR or (F, H, W), uint8 (or float in [0, 1])
    n_frames, pyramid, blur, expected_size
        As for :func:`read_frames`.

    Returns
    -------
    grey : ndarray, shape (F, H', W'), float32
    colour : ndarray, shape (F, H', W', 3), uint8
    """
    images = np.asarray(images)
    if images.ndim not in (3, 4) or len(images) == 0:
        raise TrackingError(f"frames must be an array of shape (F, H, W[, 3]), got {images.shape}")
    if images.dtype.kind == "f":
        if not np.isfinite(images).all():
            raise TrackingError("frames hold non-finite values")
        images = np.clip(images * 255.0 + 0.5, 0, 255).astype(np.uint8)
    pairs = [_frame(img, f"frame {k}", pyramid, blur, expected_size) for k, img in enumerate(images[:n_frames])]
    return np.stack([g for g, _ in pairs]), np.stack([c for _, c in pairs])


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
