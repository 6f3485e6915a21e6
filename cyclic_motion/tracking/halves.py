"""Per-particle work of the dynamics split in two halves over the engine's threads.

The weighing runs in blocks on the engine's threads; the dynamics' own
per-particle work (the feet's kinematics and the planted foot of every
particle, :class:`~cyclic_motion.core.foot_contact.FootContact`) ran on all N
in one thread, a fifth of the step. Each particle's result depends on that
particle alone, so two halves give the same arrays as the whole.
"""

import numpy as np


class SplitContact:
    """A :class:`~cyclic_motion.core.foot_contact.FootContact` whose per-particle methods run in halves.

    Parameters
    ----------
    contact : FootContact
    halves : callable
        ``halves(fn, n)``: ``[fn(slice), ...]`` over slices covering
        ``range(n)`` in order, run in parallel (the engine's).
    """

    def __init__(self, contact, halves):
        self.contact, self.halves = contact, halves

    def __getattr__(self, name):
        return getattr(self.contact, name)

    def points(self, angles, rotation):
        """:meth:`FootContact.points`, shape (2 S, 3, N)."""
        parts = self.halves(lambda sl: self.contact.points(angles[sl], rotation[sl]), len(angles))
        return parts[0] if len(parts) == 1 else np.concatenate(parts, axis=-1)

    def displacement(self, before, after, rotation):
        """:meth:`FootContact.displacement`, shape (N, 3)."""
        parts = self.halves(lambda sl: self.contact.displacement(before[..., sl], after[..., sl], rotation[sl]),
                            len(rotation))
        return parts[0] if len(parts) == 1 else np.concatenate(parts, axis=0)
