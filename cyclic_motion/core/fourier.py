"""Orthonormal real Fourier basis on the phase interval [0, 1).

The basis is ``phi_0 = 1``, ``phi_{2k-1} = sqrt(2) cos(2 pi k x)``,
``phi_{2k} = sqrt(2) sin(2 pi k x)`` (k = 1, 2, ...), truncated to its first
``n_fourier`` functions. It is orthonormal in L2([0, 1]), so Euclidean geometry
of coefficient vectors *is* the functional L2 geometry of the curves: an SVD of
coefficient rows is a functional PCA. With an even ``n_fourier`` the last kept
function is a cosine without its sine (the paper keeps "the first 20").

Every curve built from these coefficients is a trigonometric polynomial, hence
exactly periodic with all derivatives matching at the wrap.
"""

import numpy as np

from .errors import ModelError


def grid(n_samples):
    """Return the reference phase grid ``j / n_samples``, shape (n_samples,)."""
    return np.arange(n_samples, dtype=np.float64) / n_samples


def basis(phase, n_fourier, deriv=0, dtype=np.float64):
    """Evaluate the basis (or its ``deriv``-th phase derivative) at ``phase``.

    Parameters
    ----------
    phase : array_like, shape (P,)
        Phases; any real values (the basis has period 1).
    n_fourier : int
        Number of basis functions.
    deriv : int
        Derivative order with respect to phase (0, 1, 2, ...).
    dtype : numpy dtype
        Of the result and of the cosines (float32: several times faster, for
        the particle filter; the phases are reduced to [0, 1) in float64
        first, so the arguments stay below ``2 pi n_fourier / 2``).

    Returns
    -------
    ndarray, shape (P, n_fourier)
    """
    phase = np.asarray(phase, dtype=np.float64).reshape(-1)
    if n_fourier < 1:
        raise ModelError(f"n_fourier must be at least 1, got {n_fourier}")
    dtype = np.dtype(dtype)
    out = np.empty((phase.size, n_fourier), dtype)
    out[:, 0] = 1.0 if deriv == 0 else 0.0
    idx = np.arange(1, n_fourier)
    k = (idx + 1) // 2
    w = 2.0 * np.pi * k
    # d^n/dx^n cos(wx) = w^n cos(wx + n pi/2); sine is the cosine shifted by -pi/2
    shift = np.where(idx % 2 == 1, 0.0, -0.5 * np.pi) + deriv * 0.5 * np.pi
    x = phase if dtype == np.float64 else (phase - np.floor(phase)).astype(dtype)
    arg = np.multiply.outer(x, w.astype(dtype))
    arg += shift.astype(dtype)
    np.cos(arg, out=out[:, 1:])
    out[:, 1:] *= (np.sqrt(2.0) * w**deriv).astype(dtype)
    return out


def check_resolution(n_fourier, n_samples):
    """Raise ModelError unless ``n_samples`` grid points resolve ``n_fourier`` functions exactly."""
    highest = n_fourier // 2
    if 2 * highest >= n_samples:
        raise ModelError(
            f"{n_samples} reference samples cannot represent {n_fourier} Fourier coefficients "
            f"(need more than {2 * highest})"
        )


def analysis_matrix(n_samples, n_fourier):
    """Matrix mapping grid samples to coefficients: ``coef = samples @ A``.

    Exact (discrete orthogonality) for trigonometric polynomials of degree
    below ``n_samples / 2``.

    Returns
    -------
    ndarray, shape (n_samples, n_fourier)
    """
    check_resolution(n_fourier, n_samples)
    return basis(grid(n_samples), n_fourier) / n_samples


def synthesis_matrix(n_samples, n_fourier):
    """Matrix mapping coefficients to grid samples: ``samples = coef @ S``.

    Returns
    -------
    ndarray, shape (n_fourier, n_samples)
    """
    return basis(grid(n_samples), n_fourier).T


def evaluate(coef, phase, deriv=0):
    """Evaluate curves given by coefficients at arbitrary phases.

    Parameters
    ----------
    coef : array_like, shape (..., n_fourier)
        Coefficients in this module's basis.
    phase : array_like, shape (P,)
        Phases (period 1).
    deriv : int
        Phase-derivative order.

    Returns
    -------
    ndarray, shape (..., P)
    """
    coef = np.asarray(coef, dtype=np.float64)
    return coef @ basis(phase, coef.shape[-1], deriv).T
