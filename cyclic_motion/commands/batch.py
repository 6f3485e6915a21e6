"""Commands over many files: a file that cannot be used is refused, the rest go on.

A user with a library of 200 files should get results for the 199 good ones.
Each refused file gets one line on stderr with its reason. The exit status
says how it went (README, "Command line"): 0 every file was processed, 1 some
were refused (the results of the rest are written), 2 none could be (a
single input's error is that one line; nothing is written).
"""

import os
import sys

from ..core.errors import CyclicMotionError

#: Exit status when some files were refused and the rest processed.
SOME_REFUSED = 1


class Batch:
    """Per-file work of one command, refusing the files that fail.

    Parameters
    ----------
    command : str
        The command's name, for the messages.
    paths : sequence of path
        Every input file.
    """

    def __init__(self, command, paths):
        self.command = command
        self.paths = [os.fspath(p) for p in paths]
        self.refused = []  # (path, reason)
        if not self.paths:
            raise CyclicMotionError("no input files given")

    def attempt(self, path, work, *args, **kwargs):
        """``work(*args, **kwargs)``, or None with ``path`` refused if it raises a :class:`CyclicMotionError`."""
        try:
            return work(*args, **kwargs)
        except CyclicMotionError as exc:
            self.refuse(path, exc)
            return None

    def refuse(self, path, reason):
        """Refuse ``path``: one line on stderr (unless it is the only input, see :meth:`require`)."""
        path = os.fspath(path)
        text = str(reason)
        if not text.startswith(path):
            text = f"{path}: {text}"
        self.refused.append((path, text))
        if len(self.paths) > 1:
            print(f"cyclic_motion {self.command}: skipped {text}", file=sys.stderr)

    def require(self, n_ok):
        """Raise (exit 2) if no file is left to work with.

        With one input its own error is the message, so a single bad file
        gives one line, as every command does for bad input.
        """
        if n_ok:
            return
        if len(self.paths) == 1 and self.refused:
            raise CyclicMotionError(self.refused[0][1])
        raise CyclicMotionError(f"none of the {len(self.paths)} files could be used (reasons above)")

    @property
    def status(self):
        """int: the exit status once the work is written: 0, or 1 if some files were refused."""
        return SOME_REFUSED if self.refused else 0

    def report(self):
        """list of dict: the refused files and reasons, for JSON reports."""
        return [{"file": p, "reason": r} for p, r in self.refused]

    def tail(self):
        """str: ``", N refused"`` for the summary line ('' if none)."""
        return f", {len(self.refused)} refused" if self.refused else ""
