"""Reading input files with errors that name the file."""

import os

from .errors import MocapFormatError

#: Inputs larger than this are refused before reading (hostile or mistaken files).
MAX_BYTES = 1 << 30


def read_bytes(path, what):
    """The content of an input file.

    Parameters
    ----------
    path : str or os.PathLike
    what : str
        What the file should be ("BVH", "NPZ", "model"), for messages.

    Returns
    -------
    bytes

    Raises
    ------
    MocapFormatError
        Missing, a directory, unreadable, or larger than :data:`MAX_BYTES`.
    """
    path = os.fspath(path)
    try:
        size = os.path.getsize(path)
        if size > MAX_BYTES:
            raise MocapFormatError(f"file is {size} bytes; larger than {MAX_BYTES}", path)
        with open(path, "rb") as fh:
            return fh.read()
    except FileNotFoundError:
        raise MocapFormatError("file not found", path) from None
    except IsADirectoryError:
        raise MocapFormatError(f"is a directory, not a {what} file", path) from None
    except PermissionError:
        raise MocapFormatError("permission denied", path) from None
