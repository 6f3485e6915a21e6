"""Domain errors raised by the core.

Every error a user can cause (bad file, bad option, mismatched data) is a
:class:`CyclicMotionError`. The command line prints ``str(error)`` as one line
and exits non-zero; Blender operators turn it into ``self.report({'ERROR'}, ...)``.
Anything else escaping the core is a bug.
"""


class CyclicMotionError(Exception):
    """Base class of every error the user can cause."""


class MocapFormatError(CyclicMotionError):
    """A motion file that cannot be parsed.

    Parameters
    ----------
    message : str
        What is wrong.
    path : str, optional
        The file.
    line : int, optional
        1-based line number in the file, where there is one.
    """

    def __init__(self, message, path=None, line=None):
        self.path = None if path is None else str(path)
        self.line = line
        self.detail = message
        where = ""
        if self.path is not None:
            where = self.path
            if line is not None:
                where += f", line {line}"
            where += ": "
        super().__init__(where + message)


class SequenceError(CyclicMotionError):
    """A motion sequence whose content cannot be used (shape, channels, values)."""


class ShortSequenceError(SequenceError):
    """A sequence too short for its cycle length to be estimated or learnt (too few cycles)."""


class RetargetError(CyclicMotionError):
    """A bone map or target armature that does not fit the source."""


class ModelError(CyclicMotionError):
    """A model file or model operation that cannot be used."""


class TrackingError(CyclicMotionError):
    """Footage, initialisation or tracker settings that cannot be used."""
