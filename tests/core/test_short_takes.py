"""Short takes (1.15-2 cycles): periods of known synthetic clips and of the CMU run 09_01, learning from them."""

import os

import numpy as np
import pytest

from cyclic_motion.core import fourier
from cyclic_motion.core.errors import SequenceError, ShortSequenceError
from cyclic_motion.core.joint_period import estimate_periods
from cyclic_motion.core.mocap_io import read_sequence
from cyclic_motion.core.model import CyclicMotionModel
from cyclic_motion.core.period import estimate_period, knee_event_period
from cyclic_motion.core.sequence import MotionSequence

from .test_model import CHANNELS, COMPS, MEAN, NF, SIGMA
from .test_period import gait_signal

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
MOCAP = os.path.join(REPO, "sample_scenes", "mocap")


def clip(z, name="clip", fps=120.0):
    return (z, fps, name, None)


@pytest.mark.parametrize("seed", range(16))
def test_short_synthetic_clip_period_within_one_percent(seed):
    rng = np.random.default_rng(100 + seed)
    period, cycles = rng.uniform(80, 170), rng.uniform(1.2, 1.9)
    z = gait_signal(int(cycles * period), period, noise=0.1, missing=0.1, seed=seed)
    est = estimate_periods([clip(z)])[0]
    assert est.method == "eq1-short-joint"
    assert abs(est.period - period) < 0.01 * period  # fewer cycles than eq. (1)'s two: 1 %, not 1 frame
    assert est.n_cycles == pytest.approx(len(z) / est.period)


def test_joint_estimate_over_clips_of_similar_cadence():
    # five takes at 1.2-1.6 cycles of periods within 2 % of each other (one subject, one speed)
    periods = np.array([90.0, 91.3, 89.2, 90.6, 92.0])
    clips = [clip(gait_signal(int(c * p), p, noise=0.2, missing=0.1, seed=20 + i), f"take{i}")
             for i, (p, c) in enumerate(zip(periods, (1.2, 1.3, 1.45, 1.6, 1.25)))]
    est = estimate_periods(clips)
    assert np.abs(np.array([e.period for e in est]) - periods).max() < 1.0
    assert {e.method for e in est} == {"eq1-short-joint"}


def test_long_clips_keep_eq1_and_short_ones_join_them():
    z_long = gait_signal(500, 125.0, seed=30)
    z_short = gait_signal(170, 126.0, noise=0.2, seed=31)
    est = estimate_periods([clip(z_long, "long"), clip(z_short, "short")])
    assert est[0].method == "eq1" and est[0].period == estimate_period(z_long, 120.0).period
    assert est[1].method == "eq1-short-joint" and abs(est[1].period - 126.0) < 1.0


def test_clip_below_the_limit_is_refused_with_its_reason():
    ok = clip(gait_signal(160, 110.0, seed=40), "ok.bvh")
    one = clip(gait_signal(118, 110.0, seed=41), "one_cycle.bvh")  # 1.07 cycles
    with pytest.raises(ShortSequenceError, match="one_cycle.bvh.*cycles"):
        estimate_periods([ok, one])
    est = estimate_periods([ok, one], return_errors=True)
    assert abs(est[0].period - 110.0) < 1.0
    assert isinstance(est[1], ShortSequenceError) and "one_cycle.bvh" in str(est[1])
    assert isinstance(est[1], SequenceError)  # what callers that skip bad files catch


def test_cmu_run_09_01_period_agrees_with_knee_flexion_peaks():
    seq = read_sequence(os.path.join(MOCAP, "09_01.bvh"))
    with pytest.raises(ShortSequenceError, match="two cycles"):
        estimate_period(seq.angles, seq.fps, name="09_01.bvh")
    est = estimate_periods([(seq.angles, seq.fps, "09_01.bvh", seq.channels)])[0]
    knee = knee_event_period(seq.angles, seq.channels, seq.fps)  # one swing peak per leg: half a cycle apart
    assert est.method == "eq1-short-joint" and 1.5 < est.n_cycles < 1.8
    assert 80 <= est.period <= 100  # running at 120 fps: 0.67-0.83 s per cycle
    assert abs(est.period - knee) <= 3.0
    cut = seq.angles[: int(1.25 * est.period)]  # the same run cut to 1.25 cycles
    assert abs(estimate_periods([(cut, seq.fps, "cut", None)])[0].period - est.period) <= 3.0


def short_walk(seed, n_cycles):
    """A clip of ``n_cycles`` from the known model of test_model (one score vector per cycle)."""
    rng = np.random.default_rng(seed)
    period = rng.uniform(110, 130)
    offset = rng.uniform(0, period)
    t = np.arange(int(n_cycles * period))
    cyc = np.floor((t - offset) / period).astype(int)
    scores = rng.standard_normal((cyc.max() - cyc.min() + 1, 2)) * SIGMA
    coef = MEAN + np.einsum("tq,qmf->tmf", scores[cyc - cyc.min()], COMPS)
    angles = np.einsum("tmf,tf->tm", coef, fourier.basis((t - offset) / period, NF))
    angles += 0.004 * rng.standard_normal(angles.shape)
    return MotionSequence(angles, CHANNELS, 120.0, source=f"short{seed}.npz"), period


def test_model_learns_from_short_takes_with_their_incomplete_cycles_missing():
    data = [short_walk(s, c) for s, c in zip(range(10), np.linspace(1.3, 1.9, 10))]
    model = CyclicMotionModel(n_components=2, n_fourier=NF).fit([d[0] for d in data])
    assert set(model.period_methods_) == {"eq1-short-joint"}
    # every cycle has its own scores, so 1.3-1.9 cycles pin the period less than a strictly periodic signal
    rel = np.abs(model.periods_ / [d[1] for d in data] - 1)
    assert np.median(rel) < 0.01 and rel.max() < 0.04
    # the incomplete cycles are in the design matrix, partly observed
    frac = model.fpca_.observed.mean(axis=(1, 2))
    assert (frac < 0.95).sum() >= 10 and model.converged_
    grid = np.arange(256) / 256
    truth = fourier.basis(grid, NF) @ MEAN.T
    assert np.sqrt(((model.evaluate(grid) - truth) ** 2).mean()) < 0.03 * np.ptp(truth)


def test_fit_refuses_a_clip_below_the_limit_naming_it():
    data = [short_walk(s, 1.5)[0] for s in range(3)] + [short_walk(9, 1.0)[0]]
    with pytest.raises(ShortSequenceError, match="short9.npz"):
        CyclicMotionModel(n_components=1, n_fourier=NF).fit(data)


def test_clip_of_one_cycle_folding_at_half_of_it_is_refused():
    # 120 frames (0.92 cycle) of a walk from the known model fold best at half its period;
    # alone nothing tells the two apart, but the other take shows the whole cycle
    from .test_model import walk

    seq, _, period, _, _ = walk(1)
    one = (seq.angles[:120], 120.0, "one.bvh", None)
    alone = estimate_periods([one])[0]
    assert abs(alone.period - period / 2) < 0.05 * period
    est = estimate_periods([(seq.angles, 120.0, "long", None), one], return_errors=True)
    assert abs(est[0].period - period) < 1.0
    assert isinstance(est[1], ShortSequenceError) and "one.bvh" in str(est[1])
    assert "1/2 of the other clips' cycle" in str(est[1])


def test_learn_command_on_the_shipped_runs_writes_model_report_and_figure(tmp_path):
    from cyclic_motion.cli import main

    runs = [os.path.join(MOCAP, f"{n}.bvh") for n in ("09_01", "09_02", "09_05")]
    out, report, plots = tmp_path / "run.npz", tmp_path / "r.json", tmp_path / "plots"
    assert main(["learn", *runs, "--out", str(out), "--json", str(report), "--plot-dir", str(plots)]) == 0
    import json

    rows = json.loads(report.read_text())["sequences"]
    assert [r["file"] for r in rows] == runs and {r["period_method"] for r in rows} == {"eq1-short-joint"}
    for r in rows:
        seq = read_sequence(r["file"])
        assert abs(r["period"] - knee_event_period(seq.angles, seq.channels, seq.fps)) <= 3.0
    model = CyclicMotionModel.load(out)
    assert model.converged_ and 0.65 < model.period_seconds_ < 0.83  # a run: 0.7-0.8 s per cycle
    assert (plots / "stn.png").read_bytes()[:4] == b"\x89PNG" and (plots / "aligned.png").exists()
