"""The particles' model angles from the phase table against the model's own evaluation."""

import numpy as np

from cyclic_motion.core import fourier
from cyclic_motion.tracking.pose_batch import ModelAngles


def test_table_angles_equal_the_model_on_random_phases_and_coefficients(model):
    channels = model.channels_[::2]
    angles = ModelAngles(model, channels)
    rng = np.random.default_rng(3)
    n = 2000
    phase = rng.uniform(-2.0, 3.0, n)                      # any real phase: period 1
    phase[:3] = [0.0, 1.0 - 1e-12, 0.5 / ModelAngles.PHASES]  # the wrap and a point between grid phases
    coeffs = 2.0 * model.sigma_ * rng.standard_normal((n, model.n_components_))
    got = angles(phase, coeffs)
    assert got.shape == (n, len(channels)) and got.dtype == np.float32
    # float64 definition: mu(psi) + sum_k c_k v_k(psi) over the model's own Fourier coefficients
    idx = [model.channels_.index(c) for c in channels]
    b = fourier.basis(phase, model.mean_coef_.shape[1])
    ref = b @ model.mean_coef_[idx].T + np.einsum("nk,nf,kmf->nm", coeffs, b, model.components_coef_[:, idx])
    scale = np.abs(ref).max()
    err = np.abs(got - ref).max()
    # float32 rounding of the angles (~1e-7 relative) and the interpolation (bounded below)
    assert err < 1e-5 * max(scale, 1.0), err
    # the features' matrix product (the definition in float32) agrees as closely
    assert np.abs(angles.exact(phase, coeffs) - ref).max() < 1e-5 * max(scale, 1.0)
    # one particle alone gives its row of the batch (no dependence on the batch)
    np.testing.assert_array_equal(angles(phase[5:6], coeffs[5:6])[0], got[5])


def test_table_interpolation_error_is_below_its_bound(model):
    """Linear interpolation on G phases errs by at most max|theta''| / (8 G^2) between grid phases."""
    angles = ModelAngles(model, model.channels_)
    G = ModelAngles.PHASES
    mid = (np.arange(0, G, 97) + 0.5) / G                  # halfway between grid phases: the worst case
    zero = np.zeros((len(mid), model.n_components_))
    b = fourier.basis(mid, model.mean_coef_.shape[1])
    b2 = fourier.basis(np.linspace(0, 1, 2048, endpoint=False), model.mean_coef_.shape[1], deriv=2)
    bound = np.abs(b2 @ model.mean_coef_.T).max() / (8 * G**2)
    err = np.abs(angles(mid, zero) - b @ model.mean_coef_.T).max()
    assert bound < 1e-5 and err < bound + 2e-6, (err, bound)
