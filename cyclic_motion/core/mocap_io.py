"""Read and write motion sequences by file extension (``.bvh`` or ``.npz``)."""

import os

from .atomic import atomic_write
from .bvh import format_bvh, read_bvh
from .errors import MocapFormatError
from .npz_io import read_npz, write_npz

#: File extensions the readers accept.
EXTENSIONS = (".bvh", ".npz")


def read_sequence(path, scale=None, trim=True):
    """Read a BVH or NPZ file into a :class:`~cyclic_motion.core.sequence.MotionSequence`.

    Parameters
    ----------
    path : str or os.PathLike
    scale : float, optional
        BVH only: metres per file unit (detected if None).
    trim : bool
        BVH only: drop calibration frames.
    """
    path = os.fspath(path)
    ext = os.path.splitext(path)[1].lower()
    if ext == ".bvh":
        return read_bvh(path, scale=scale, trim=trim)
    if ext == ".npz":
        return read_npz(path)
    raise MocapFormatError(f"unsupported file type {ext or '(none)'!r}; expected one of {', '.join(EXTENSIONS)}", path)


def read_mocap(path):
    """A BVH or NPZ motion file as a :class:`~cyclic_motion.core.sequence.MotionSequence` (the public API's reader).

    BVH units are detected and calibration frames dropped, as the command line does.
    """
    return read_sequence(path)


def write_sequence(sequence, path):
    """Write a sequence as NPZ or BVH (by extension), atomically."""
    path = os.fspath(path)
    ext = os.path.splitext(path)[1].lower()
    if ext == ".npz":
        write_npz(sequence, path)
    elif ext == ".bvh":
        text = format_bvh(sequence)
        with atomic_write(path, "w") as fh:
            fh.write(text)
    else:
        raise MocapFormatError(f"unsupported output type {ext or '(none)'!r}; expected .bvh or .npz", path)
