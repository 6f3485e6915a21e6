"""NPZ sequence files: ``angles``, ``channels``, ``fps``; optional ``root_position``,
``root_rotation``, ``rotation_order``, ``source`` and ``skeleton_*`` keys.

NaN in ``angles`` is the one marker of missing data. Files are read with
``allow_pickle=False``: an NPZ never runs code.
"""

import io
import os
import zipfile

import numpy as np

from .atomic import atomic_write
from .errors import MocapFormatError, SequenceError
from .files import read_bytes
from .sequence import MotionSequence
from .skeleton import Skeleton

REQUIRED = ("angles", "channels", "fps")


def sequence_arrays(sequence):
    """The arrays an NPZ sequence file holds.

    Parameters
    ----------
    sequence : MotionSequence

    Returns
    -------
    dict of str to ndarray
    """
    arrays = {
        "angles": sequence.angles,
        "channels": np.array(sequence.channels, dtype=str),
        "fps": np.float64(sequence.fps),
        "rotation_order": np.array(sequence.rotation_order),
        "source": np.array(sequence.source),
    }
    if sequence.root_position is not None:
        arrays["root_position"] = sequence.root_position
    if sequence.root_rotation is not None:
        arrays["root_rotation"] = sequence.root_rotation
    if sequence.skeleton is not None:
        arrays.update(sequence.skeleton.to_arrays())
    return arrays


def write_npz(sequence, path):
    """Write a sequence to an NPZ file atomically (nothing partial on failure)."""
    buf = io.BytesIO()
    np.savez_compressed(buf, **sequence_arrays(sequence))
    with atomic_write(path, "wb") as fh:
        fh.write(buf.getvalue())


def load_npz_arrays(path, what="NPZ"):
    """Load every array of an NPZ file, with errors that name the file.

    Returns
    -------
    dict of str to ndarray
    """
    path = os.fspath(path)
    data = read_bytes(path, what)
    if data[:4] != b"PK\x03\x04":
        # np.load would take anything else for a pickle; say what it really is.
        raise MocapFormatError(f"not a valid {what} file (no zip signature)", path)
    try:
        with np.load(io.BytesIO(data), allow_pickle=False) as z:
            return {k: z[k] for k in z.files}
    except ValueError as exc:
        if "pickle" in str(exc):
            raise MocapFormatError(f"{what} holds Python objects (pickles), which are not read", path) from None
        raise MocapFormatError(f"not a valid {what} file ({exc})", path) from None
    except (zipfile.BadZipFile, OSError, EOFError, KeyError) as exc:
        raise MocapFormatError(f"not a valid {what} file ({exc.__class__.__name__}: {exc})", path) from None


def _numeric(arrays, key, path, shape=None):
    a = np.asarray(arrays[key])
    if a.dtype.kind not in "fiub":
        raise MocapFormatError(f"key {key!r} must be numeric, got dtype {a.dtype}", path)
    a = a.astype(np.float64)
    if shape is not None and a.shape != shape:
        raise MocapFormatError(f"key {key!r} must have shape {shape}, got {a.shape}", path)
    return a


def read_npz(path):
    """Read an NPZ sequence file.

    Raises
    ------
    MocapFormatError
        Missing keys, wrong shapes or types, infinite values, not an NPZ.
    """
    path = os.fspath(path)
    arrays = load_npz_arrays(path)
    missing = [k for k in REQUIRED if k not in arrays]
    if missing:
        raise MocapFormatError(f"missing key(s) {missing}; an NPZ sequence needs {list(REQUIRED)}", path)
    angles = _numeric(arrays, "angles", path)
    if angles.ndim != 2:
        raise MocapFormatError(f"key 'angles' must be 2-D (frames, channels), got shape {angles.shape}", path)
    channels = np.asarray(arrays["channels"])
    if channels.dtype.kind not in "US" or channels.ndim != 1:
        raise MocapFormatError("key 'channels' must be a 1-D array of strings", path)
    T = angles.shape[0]
    if T == 0:
        raise MocapFormatError("no frames", path)
    fps = _numeric(arrays, "fps", path)
    if fps.size != 1:
        raise MocapFormatError("key 'fps' must be a single number", path)
    inf = np.isinf(angles)
    if inf.any():
        t, j = np.argwhere(inf)[0]
        name = channels[j] if j < len(channels) else j
        raise MocapFormatError(f"infinite value at frame {t}, channel {name}", path)
    root_position = _numeric(arrays, "root_position", path, (T, 3)) if "root_position" in arrays else None
    root_rotation = _numeric(arrays, "root_rotation", path, (T, 3)) if "root_rotation" in arrays else None
    for key, value in (("root_position", root_position), ("root_rotation", root_rotation)):
        if value is not None and not np.all(np.isfinite(value) | np.isnan(value)):
            raise MocapFormatError(f"key {key!r} has infinite values", path)
    order = str(arrays["rotation_order"]) if "rotation_order" in arrays else "ZYX"
    source = str(arrays["source"]) if "source" in arrays and str(arrays["source"]) else os.path.basename(path)
    try:
        skeleton = Skeleton.from_arrays(arrays)
        return MotionSequence(
            angles=angles,
            channels=tuple(str(c) for c in channels),
            fps=float(fps.reshape(())),
            root_position=root_position,
            root_rotation=root_rotation,
            rotation_order=order,
            skeleton=skeleton,
            source=source,
        )
    except SequenceError as exc:
        raise MocapFormatError(str(exc), path) from None
    except (KeyError, ValueError, TypeError) as exc:
        raise MocapFormatError(f"malformed skeleton keys ({exc})", path) from None
