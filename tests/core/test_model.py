"""CyclicMotionModel on data generated from a known model, and on the shipped CMU walks."""

import json
import os

import numpy as np
import pytest

from cyclic_motion.core import fourier
from cyclic_motion.core.errors import ModelError, SequenceError
from cyclic_motion.core.model import SCHEMA_VERSION, CyclicMotionModel
from cyclic_motion.core.sequence import MotionSequence

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
MOCAP = os.path.join(REPO, "sample_scenes", "mocap")
CHANNELS = ("LeftUpLeg:Xrotation", "LeftLeg:Xrotation", "RightUpLeg:Xrotation", "RightLeg:Xrotation",
            "Spine:Zrotation")
NF = 9
SIGMA = np.array([0.12, 0.04])


def true_model():
    """Mean and 2 orthonormal components as Fourier coefficients (m, NF)."""
    rng = np.random.default_rng(0)
    mean = np.zeros((5, NF))
    # channel 0 (the phase-origin channel) has its single minimum at phase 0, so
    # the generator's cycles (which draw one score each) start where the
    # model's do; a phase-origin shift would make each model cycle straddle two
    mean[0, 1], mean[0, 3] = -0.45, -0.08
    mean[1:, 1:5] = rng.standard_normal((4, 4)) * 0.3
    comps = np.zeros((2, 5, NF))
    raw = rng.standard_normal((2, 5, 5))
    comps[:, :, :5] = raw
    q, _ = np.linalg.qr(comps.reshape(2, -1).T)
    return mean, q.T.reshape(2, 5, NF)


_G = np.arange(20000) / 20000
MEAN, COMPS = true_model()


def walk(seed, n_cycles=7, missing=0.1, noise=0.004):
    rng = np.random.default_rng(seed)
    period = rng.uniform(110, 150)
    offset = rng.uniform(0, period)
    n_frames = int(n_cycles * period)
    t = np.arange(n_frames)
    cyc = np.floor((t - offset) / period).astype(int)
    scores = rng.standard_normal((cyc.max() - cyc.min() + 1, 2)) * SIGMA
    coef = MEAN + np.einsum("tq,qmf->tmf", scores[cyc - cyc.min()], COMPS)
    angles = np.einsum("tmf,tf->tm", coef, fourier.basis((t - offset) / period, NF))
    angles += noise * rng.standard_normal(angles.shape)
    truth = angles.copy()
    angles[rng.random(angles.shape) < missing] = np.nan
    return MotionSequence(angles, CHANNELS, 120.0, source=f"walk{seed}"), truth, period, offset, scores


@pytest.fixture(scope="module")
def synthetic():
    data = [walk(s) for s in range(6)]
    model = CyclicMotionModel(n_components=2, n_fourier=NF).fit([d[0] for d in data])
    return model, data


def test_fit_recovers_periods_offsets_mean_and_components(synthetic):
    model, data = synthetic
    periods = np.array([d[2] for d in data])
    offsets = np.array([d[3] for d in data])
    np.testing.assert_allclose(model.periods_, periods, atol=0.5)
    # the data's mean cycle is the true mean plus the components at the sample
    # mean of the drawn scores; phase 0 is the minimum of its channel 0
    drawn = np.concatenate([d[4] for d in data]).mean(axis=0)
    data_mean = MEAN + np.einsum("q,qmf->mf", drawn, COMPS)
    origin = float(_G[np.argmin(fourier.evaluate(data_mean[0], _G))])
    true_off = np.mod(offsets + origin * periods, periods)
    d = np.mod(model.offsets_ - true_off + periods / 2, periods) - periods / 2
    assert np.abs(d).max() < 1.0
    grid = np.arange(200) / 200
    # the origin is the arg-min of a fitted curve with a broad minimum: allow
    # it 1 % of a cycle, then the shape must match
    shifts = np.linspace(-0.02, 0.02, 81)
    errs = [np.abs(model.evaluate(grid) - fourier.evaluate(data_mean, grid + origin + d).T).max() for d in shifts]
    assert abs(shifts[int(np.argmin(errs))]) <= 0.01
    assert min(errs) < 0.02
    for k in range(2):
        est = fourier.evaluate(model.components_coef_[k], grid).ravel()
        ref = fourier.evaluate(COMPS[k], grid + origin).ravel()
        assert abs(est @ ref) / (np.linalg.norm(est) * np.linalg.norm(ref)) > 0.97
    np.testing.assert_allclose(model.sigma_, SIGMA, rtol=0.35)
    assert model.converged_ and model.alignment_.converged


def test_evaluate_at_real_phases_and_periodic_derivatives(synthetic):
    model, _ = synthetic
    c = np.array([0.1, -0.05])
    psi = np.array([0.123456, 0.5, 0.99999])
    b = fourier.basis(psi, NF)
    expect = b @ (model.mean_coef_ + np.einsum("q,qmf->mf", c, model.components_coef_)).T
    np.testing.assert_allclose(model.evaluate(psi, c), expect, atol=1e-12)
    for d in range(3):
        np.testing.assert_allclose(model.evaluate([0.0], c, d), model.evaluate([1.0], c, d), atol=1e-8)


def test_synthesize_period_fps_and_coefficients(synthetic):
    model, _ = synthetic
    seq = model.synthesize([1.0, -2.0], n_cycles=3, fps=60.0, speed=1.25)
    period = model.period_seconds_ * 60.0 / 1.25
    assert seq.fps == 60.0 and seq.n_frames == int(round(3 * period))
    assert seq.channels == CHANNELS and not np.isnan(seq.angles).any()
    c = np.array([1.0, -2.0]) * model.sigma_
    np.testing.assert_allclose(seq.angles[7], model.evaluate([7 / period], c)[0], atol=1e-12)
    with pytest.raises(ModelError):
        model.synthesize([1, 2, 3])


def test_project_pose_recovers_coefficients_and_phase(synthetic):
    model, _ = synthetic
    c = np.array([0.1, -0.03])
    pose = model.evaluate([0.3131], c)[0]  # between grid points
    c_hat, psi = model.project_pose(pose)
    assert abs(psi - 0.3131) < 1e-3
    # MAP: the prior shrinks what one pose determines weakly; the pose itself is reproduced
    assert abs(c_hat[0] - c[0]) < 0.25 * model.sigma_[0]
    noise = np.sqrt(model.noise_variance_)
    assert np.abs(model.evaluate([psi], c_hat)[0] - pose).max() < 3 * noise
    pose[2] = np.nan
    c_nan, psi_nan = model.project_pose(pose)
    assert abs(psi_nan - 0.3131) < 0.02


def test_fill_beats_linear_interpolation_on_contiguous_gaps(synthetic):
    model, _ = synthetic
    seq, truth, _, _, _ = walk(99, missing=0.0)
    rng = np.random.default_rng(5)
    gappy = seq.copy()
    n = seq.n_frames
    for a in range(len(CHANNELS)):
        s = rng.integers(0, int(0.7 * n))
        gappy.angles[s: s + int(0.3 * n), a] = np.nan
    hidden = np.isnan(gappy.angles)
    filled = model.fill(gappy)
    assert not np.isnan(filled.angles).any()
    np.testing.assert_array_equal(filled.angles[~hidden], gappy.angles[~hidden])
    lin = gappy.angles.copy()
    for a in range(lin.shape[1]):
        ok = ~np.isnan(lin[:, a])
        lin[:, a] = np.interp(np.arange(n), np.flatnonzero(ok), lin[ok, a])
    rmse = np.sqrt(np.mean((filled.angles[hidden] - truth[hidden]) ** 2))
    rmse_lin = np.sqrt(np.mean((lin[hidden] - truth[hidden]) ** 2))
    assert rmse < 0.25 * rmse_lin


def test_save_load_and_dict_round_trip(synthetic, tmp_path):
    model, _ = synthetic
    path = tmp_path / "m.npz"
    model.save(path)
    loaded = CyclicMotionModel.load(path)
    psi = np.linspace(0, 1, 13)
    np.testing.assert_allclose(loaded.evaluate(psi, [0.1, 0.2]), model.evaluate(psi, [0.1, 0.2]))
    np.testing.assert_array_equal(loaded.sigma_, model.sigma_)
    np.testing.assert_array_equal(loaded.root_tilt_, model.root_tilt_)
    assert loaded.channels_ == model.channels_ and loaded.sources_ == model.sources_
    d = model.to_dict()
    old = {k: v for k, v in d.items() if k != "root_tilt"}   # saved before the tilt was learnt
    np.testing.assert_array_equal(CyclicMotionModel.from_dict(old).root_tilt_, np.eye(3))
    if model.root_tilt_curve_ is not None:
        np.testing.assert_array_equal(loaded.root_tilt_curve_, model.root_tilt_curve_)
    # saved before the tilt curve was learnt: none (the tracker's tilt then stays free)
    assert CyclicMotionModel.from_dict({k: v for k, v in d.items() if k != "root_tilt_curve"}).root_tilt_curve_ is None
    bad = dict(d, root_tilt_curve=[[1.0, 0.0, 0.0]])
    with pytest.raises(ModelError, match="inconsistent shapes"):
        CyclicMotionModel.from_dict(bad)
    text = json.dumps(d)  # plain lists/floats/strings only
    again = CyclicMotionModel.from_dict(json.loads(text))
    np.testing.assert_allclose(again.evaluate(psi), model.evaluate(psi))
    for key in ("schema_version", "channels", "n_samples", "n_fourier", "mean", "components", "sigma",
                "explained_variance_ratio", "periods", "sources"):
        assert key in d
    d["schema_version"] = SCHEMA_VERSION + 1
    with pytest.raises(ModelError, match="schema version"):
        CyclicMotionModel.from_dict(d)
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(ModelError):
        CyclicMotionModel.load(tmp_path / "junk.npz")


def test_unfitted_and_bad_training_sets():
    with pytest.raises(ModelError, match="not fitted"):
        CyclicMotionModel().evaluate([0.0])
    with pytest.raises(SequenceError, match="no training sequences"):
        CyclicMotionModel().fit([])
    a, _, _, _, _ = walk(1)
    b, _, _, _, _ = walk(2)
    other = MotionSequence(b.angles[:, :4], CHANNELS[:4], 120.0, source="other.npz")
    with pytest.raises(SequenceError, match="other.npz.*lacks"):
        CyclicMotionModel().fit([a, other])
    dead = b.copy()
    dead.angles[:, 4] = np.nan
    a2 = a.copy()
    a2.angles[:, 4] = np.nan
    with pytest.raises(SequenceError, match="Spine:Zrotation"):
        CyclicMotionModel().fit([a2, dead])
    short = MotionSequence(a.angles[:120], CHANNELS, 120.0, source="short.npz")  # 0.8-1.1 cycles
    with pytest.raises(SequenceError, match="short.npz.*cycle"):
        CyclicMotionModel().fit([a, short])


def test_iter_fit_reports_progress_and_fits():
    seqs = [walk(s)[0] for s in (5, 6)]
    model = CyclicMotionModel(n_components=1, n_fourier=NF)
    steps = list(model.iter_fit(seqs))
    fractions = [f for f, _ in steps]
    assert fractions == sorted(fractions) and fractions[-1] == 1.0
    assert all(isinstance(msg, str) and msg for _, msg in steps)
    assert model.n_components_ == 1


def test_channel_order_may_differ_between_sequences():
    a, _, _, _, _ = walk(3)
    b, _, _, _, _ = walk(4)
    order = list(reversed(CHANNELS))
    m = CyclicMotionModel(n_components=1, n_fourier=NF).fit([a, b.select(order)])
    assert m.channels_ == CHANNELS


@pytest.fixture(scope="module")
def cmu_model():
    from cyclic_motion.core.mocap_io import read_sequence

    train = [read_sequence(os.path.join(MOCAP, f"{n}.bvh")) for n in ("07_01", "07_02", "07_03", "07_06")]
    return CyclicMotionModel().fit(train)


def test_cmu_walks_learn_and_converge(cmu_model):
    m = cmu_model
    assert m.converged_ and m.alignment_.converged
    assert 1 <= m.n_components_ <= 10
    assert np.cumsum(m.explained_variance_ratio_)[-1] >= 0.9 or m.n_components_ == 10
    assert 1.0 < m.stride_length_ < 2.0  # metres per cycle for a normal walk
    # phase 0 is maximum left hip flexion: the mean LeftUpLeg:Xrotation is lowest there
    j = m.channels_.index("LeftUpLeg:Xrotation")
    grid = np.arange(400) / 400
    idx = int(np.argmin(m.evaluate(grid)[:, j]))
    assert min(idx, 400 - idx) <= 8
    # the skeleton travels through the plain-dict form (Blender custom properties)
    again = CyclicMotionModel.from_dict(json.loads(json.dumps(m.to_dict())))
    assert again.skeleton_.names == m.skeleton_.names
    walk_ = again.synthesize([1.0], n_cycles=1)
    assert walk_.skeleton is not None and walk_.channels == m.channels_


@pytest.mark.parametrize("name", ["07_12", "02_01"])
def test_cmu_fill_held_out_walk_beats_linear(cmu_model, name):
    from cyclic_motion.core.mocap_io import read_sequence

    seq = read_sequence(os.path.join(MOCAP, f"{name}.bvh"))
    rng = np.random.default_rng(0)
    moving = np.flatnonzero(np.ptp(seq.angles, axis=0) > 1e-6)
    gappy = seq.copy()
    n = seq.n_frames
    for a in moving:
        s = rng.integers(0, int(0.7 * n))
        gappy.angles[s: s + int(0.3 * n), a] = np.nan
    hidden = np.isnan(gappy.angles)
    filled = cmu_model.fill(gappy)
    lin = gappy.angles.copy()
    for a in moving:
        ok = ~np.isnan(lin[:, a])
        lin[:, a] = np.interp(np.arange(n), np.flatnonzero(ok), lin[ok, a])
    rmse = np.sqrt(np.mean((filled.angles[hidden] - seq.angles[hidden]) ** 2))
    rmse_lin = np.sqrt(np.mean((lin[hidden] - seq.angles[hidden]) ** 2))
    assert rmse < 0.5 * rmse_lin
