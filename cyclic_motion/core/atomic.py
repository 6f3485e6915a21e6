"""Write files so that a failure never leaves a partial file over an existing one."""

import contextlib
import os
import tempfile

from .errors import CyclicMotionError


@contextlib.contextmanager
def atomic_write(path, mode="wb"):
    """Open a temporary file beside ``path``; move it over ``path`` only on success.

    Parameters
    ----------
    path : str or os.PathLike
        Final destination.
    mode : {"wb", "w"}
        Binary or text.

    Yields
    ------
    file object
        Write to it; if the block raises, the temporary file is removed and
        ``path`` is untouched.
    """
    path = os.fspath(path)
    directory = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(directory):
        raise CyclicMotionError(f"{path}: directory {directory} does not exist")
    if os.path.isdir(path):
        raise CyclicMotionError(f"{path}: is a directory")
    try:
        fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=os.path.basename(path), dir=directory)
    except OSError as exc:
        raise CyclicMotionError(f"{path}: cannot write ({exc.strerror})") from exc
    try:
        with os.fdopen(fd, mode, **({} if "b" in mode else {"encoding": "utf-8"})) as fh:
            yield fh
        # mkstemp makes the file private (0600); give it the permissions open() would.
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
