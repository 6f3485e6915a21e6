"""The two-sided silhouette term against the clip's foreground (:mod:`..foreground`).

It stands for the per-pixel silhouette likelihood (the area of the symmetric
difference between the body's projection and the foreground) in soft form,
estimated from samples on both sides:

* body on background: every ``stride``-th surface point's distance to the
  foreground (distance transform of the mask), truncated at 3 sigma_px;
* foreground off the body: points spread evenly along the foreground's
  outline, each's image distance to the nearest limb (its projected axis
  segment less its projected radius), truncated likewise. Where the body
  leaves foreground uncovered, part of the outline lies outside it.

Each side's mean cost ``d^2 / (2 sigma_px^2)`` is scaled by the number of
roughly independent pixel measurements it stands for: the foreground's area
in sigma_px x sigma_px patches for the body side, its outline's length in
sigma_px for the outline side. Both scales are set by the frame, not by the
particle: scaling the body side by the body's own projected area would reward
a smaller, farther body, the bias of a one-sided term (the feasibility
prototype's finding, docs/OVERVIEW.md). With both sides the image size of the
body, which scales as 1 / depth, is measured.
"""

import numpy as np

from ..kernels import outline_distances
from ..likelihood import bilinear, project
from .base import Term


class SilhouetteTerm(Term):
    """Two-sided silhouette log-density per particle.

    Parameters
    ----------
    foreground : ForegroundModel
    K : ndarray, shape (3, 3)
        At the frames' resolution.
    sigma_px : float
        Pixel scale of both sides.
    stride : int
        Every ``stride``-th body surface point is read.
    """

    name = option = "silhouette"
    tempered = True
    needs_surface = True

    def __init__(self, foreground, K, sigma_px, stride=3):
        self.foreground = foreground
        self.K = np.asarray(K, dtype=np.float64)
        self.sigma_px = float(sigma_px)
        self.stride = int(stride)

    @classmethod
    def build(cls, problem, options, geometry, shared):
        width = problem.camera.resolution[0]
        return cls(shared.foreground(), problem.camera.K, options.silhouette_px * width / 640.0)

    def begin_frame(self, t):
        self.foreground[t]

    @property
    def cap(self):
        """Distances are truncated here, pixels."""
        return 3.0 * self.sigma_px

    def distance(self, t):
        """The distance map the engine's surface pass reads for the body side (None without foreground)."""
        return self.foreground.distance(t)

    def __call__(self, m):
        return self.combine(m.t, m.body, m.geometry.body_points(self.stride), m.axes, m.geometry.radii, m.axes_uvz,
                            m.scale)

    def of_points(self, t, points, axes, radii, projected=None, projected_axes=None):
        """Log-density per particle from whole-array geometry (the reference the engine's pass is tested against).

        Parameters
        ----------
        t : int
            Frame.
        points : ndarray, shape (L, S, 3, N), or None
            Surface samples, camera coordinates (unused, may be None, with ``projected``).
        axes : ndarray, shape (L, 2, 3, N)
            Limb axes, camera coordinates.
        radii : ndarray, shape (L, 2)
            Lateral radii at the axis ends, metres.
        projected : tuple of ndarray, shape (L, S, N) each, optional
            ``project(self.K, points)`` if the caller has it already.
        projected_axes : tuple of ndarray, shape (L, 2, N) each, optional

        Returns
        -------
        ndarray, shape (N,)
            0 for a frame without foreground.
        """
        if projected is None:
            u, v, _ = project(self.K, points[:, :: self.stride])
        else:
            u, v = projected[0][:, :: self.stride], projected[1][:, :: self.stride]
        u, v = u.reshape(-1, u.shape[-1]), v.reshape(-1, v.shape[-1])
        return self.combine(t, self.body_cost(t, u, v), u.shape[0], axes, radii, projected_axes)

    def body_cost(self, t, u, v):
        """Sum of the squared truncated distances to the foreground of body points, per particle.

        Parameters
        ----------
        t : int
        u, v : ndarray, shape (P, N)
            Pixels of the body points to count.

        Returns
        -------
        ndarray, shape (N,), float32
            0 for a frame without foreground.
        """
        m = self.foreground[t]
        if m is None:
            return np.zeros(u.shape[-1], dtype=np.float32)
        off = np.minimum(bilinear(m.dist, u, v), np.float32(self.cap))
        off *= off
        return off.sum(axis=0)

    def combine(self, t, body_sum, body_count, axes, radii, projected_axes=None, scale=None):
        """The term from the body side (summed over ``body_count`` points) and the outline side.

        Parameters
        ----------
        t : int
        body_sum : ndarray, shape (N,)
        body_count : int
        axes : ndarray, shape (L, 2, 3, N)
        radii : ndarray, shape (L, 2)
        projected_axes : tuple of ndarray, shape (L, 2, N) each, optional
        scale : ndarray, shape (N,), optional
            The bodies' scales: their limbs' radii are S times ``radii``.

        Returns
        -------
        ndarray, shape (N,), float64
        """
        m = self.foreground[t]
        if m is None:
            return np.zeros(axes.shape[-1])
        cap = np.float32(self.cap)
        s2 = np.float32(2.0 * self.sigma_px**2)
        patch = np.float32(self.sigma_px**2)
        au, av, az = project(self.K, axes) if projected_axes is None else projected_axes   # (L, 2, N)
        if scale is not None:
            az = az / np.asarray(scale, np.float32)      # the kernel reads depth only for the radii: r S / z
        uncovered = outline_distances(m.samples, au, av, az, np.asarray(radii, np.float32), np.float32(self.K[0, 0]),
                                      cap)
        body_side = body_sum * (m.area / patch / body_count)
        fg_side = uncovered * (m.outline_px / self.sigma_px)
        return -(body_side + fg_side) / s2
