"""``python -m cyclic_motion periods | learn | fill | synth`` on the shipped CMU walks."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from cyclic_motion.cli import main
from cyclic_motion.core.mocap_io import read_sequence, write_sequence
from cyclic_motion.core.sequence import MotionSequence

from .test_period import knee_event_period

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
MOCAP = os.path.join(REPO, "sample_scenes", "mocap")
TRAIN = [os.path.join(MOCAP, f"{n}.bvh") for n in ("07_01", "07_02", "07_03", "07_06")]
HELD_OUT = [os.path.join(MOCAP, f"{n}.bvh") for n in ("07_12", "02_01")]
PNG = b"\x89PNG\r\n\x1a\n"


def run(*args):
    """The real command line in a fresh interpreter (no bpy needed)."""
    env = dict(os.environ, PYTHONPATH=REPO)
    return subprocess.run([sys.executable, "-m", "cyclic_motion", *args], cwd=REPO, env=env,
                          capture_output=True, text=True, timeout=120)


@pytest.fixture(scope="module")
def learned(tmp_path_factory):
    out = tmp_path_factory.mktemp("learn")
    model, report, plots = out / "model.npz", out / "report.json", out / "plots"
    proc = run("learn", *TRAIN, "--out", str(model), "--json", str(report), "--plot-dir", str(plots))
    assert proc.returncode == 0, proc.stderr
    return model, json.loads(report.read_text()), plots


def test_periods_on_held_out_walks_match_an_independent_estimate(tmp_path):
    out, png = tmp_path / "p.json", tmp_path / "stn.png"
    proc = run("periods", *HELD_OUT, "--json", str(out), "--plot", str(png))
    assert proc.returncode == 0, proc.stderr
    rows = json.loads(out.read_text())["sequences"]
    assert [r["file"] for r in rows] == HELD_OUT
    for r, path in zip(rows, HELD_OUT):
        assert set(r) == {"file", "period", "stn_peak", "n_frames", "fps", "method", "n_cycles"}
        assert r["method"] == "eq1" and r["n_cycles"] > 2
        assert abs(r["period"] - knee_event_period(read_sequence(path))) <= 2.0
        assert r["fps"] == pytest.approx(120.0, rel=1e-3)
    assert png.read_bytes().startswith(PNG)


def test_learn_report_model_and_figures(learned):
    model, report, plots = learned
    assert set(report) == {"sequences", "model", "seconds", "refused"} and report["refused"] == []
    assert [r["file"] for r in report["sequences"]] == TRAIN
    for r in report["sequences"]:
        assert set(r) >= {"file", "period", "offset", "n_cycles", "missing_fraction"}
        assert 0 <= r["offset"] < r["period"] and r["n_cycles"] >= 2
    m = report["model"]
    assert m["converged"] and m["iterations"] >= 1
    assert m["n_components"] == len(m["explained_variance_ratio"])
    assert "LeftUpLeg:Xrotation" in m["channels"]
    assert np.load(model)["schema_version"] == 1
    for name in ("stn.png", "aligned.png"):
        assert (plots / name).read_bytes().startswith(PNG)


def test_fill_held_out_walks_beats_linear_interpolation(learned, tmp_path):
    model = learned[0]
    rng = np.random.default_rng(1)
    for path in HELD_OUT:
        seq = read_sequence(path)
        gappy = seq.copy()
        n = seq.n_frames
        moving = np.flatnonzero(np.ptp(seq.angles, axis=0) > 1e-6)
        for a in moving:
            s = rng.integers(0, n - 40)
            gappy.angles[s: s + 40, a] = np.nan
        src, dst = tmp_path / "gappy.npz", tmp_path / "filled.npz"
        write_sequence(gappy, src)
        assert main(["fill", str(src), "--model", str(model), "--out", str(dst)]) == 0
        filled = read_sequence(dst).angles
        hidden = np.isnan(gappy.angles)
        assert not np.isnan(filled).any()
        lin = gappy.angles.copy()
        for a in moving:
            ok = ~np.isnan(lin[:, a])
            lin[:, a] = np.interp(np.arange(n), np.flatnonzero(ok), lin[ok, a])
        err = np.sqrt(np.mean((filled[hidden] - seq.angles[hidden]) ** 2))
        err_lin = np.sqrt(np.mean((lin[hidden] - seq.angles[hidden]) ** 2))
        assert err < err_lin


def test_synth_bvh_and_npz(learned, tmp_path):
    model = learned[0]
    bvh, npz = tmp_path / "walk.bvh", tmp_path / "walk.npz"
    assert main(["synth", str(model), "--out", str(bvh), "--coeffs", "1,-0.5", "--cycles", "2"]) == 0
    assert main(["synth", str(model), "--out", str(npz), "--fps", "30", "--cycles", "3"]) == 0
    a, b = read_sequence(bvh), read_sequence(npz)
    assert b.fps == 30.0 and not np.isnan(b.angles).any()
    period_s = np.mean([r["period"] for r in learned[1]["sequences"]]) / 120.0
    assert b.n_frames == pytest.approx(3 * period_s * 30, abs=1)
    assert a.skeleton is not None and abs(a.n_frames - 2 * period_s * 120) <= 2
    # the synthesised walk has the training cadence
    assert abs(knee_event_period(a) - period_s * 120) < 3


def _npz(tmp_path, name, angles, channels=("LeftUpLeg:Xrotation", "LeftLeg:Xrotation")):
    path = tmp_path / name
    write_sequence(MotionSequence(np.asarray(angles, dtype=float), channels, 120.0), path)
    return str(path)


def _walk(n=600, period=125.0):
    t = np.arange(n)
    return np.column_stack([np.sin(2 * np.pi * t / period), np.cos(2 * np.pi * t / period + 0.3) ** 3])


def test_bad_inputs_fail_cleanly_and_write_nothing(tmp_path, capsys):
    out = tmp_path / "model.npz"
    good = _npz(tmp_path, "good.npz", _walk())
    cases = {
        "short": [_npz(tmp_path, "short.npz", _walk(130))],  # 1.04 cycles: below the 1.15 limit
        "all_nan": [_npz(tmp_path, "nan.npz", np.full((600, 2), np.nan))],
        "constant": [_npz(tmp_path, "const.npz", np.ones((600, 2)))],
        "missing_file": [str(tmp_path / "absent.bvh")],
    }
    for name, files in cases.items():
        assert main(["learn", *files, "--out", str(out), "--json", str(tmp_path / "r.json")]) == 2, name
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "error" in err, (name, err)
        assert not out.exists() and not (tmp_path / "r.json").exists()
    assert "short.npz" in main_err(["periods", cases["short"][0]], capsys)
    # A file of another channel set is refused (exit 1), the rest learnt from.
    other = _npz(tmp_path, "other.npz", _walk(), ("LeftUpLeg:Xrotation", "RightLeg:Xrotation"))
    assert main(["learn", good, other, "--out", str(tmp_path / "m2.npz")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "other.npz: channels differ from" in err[0] and (tmp_path / "m2.npz").exists()
    # Inf is rejected by the reader, naming file, frame and channel
    inf = tmp_path / "inf.npz"
    np.savez(inf, angles=np.where(np.arange(1200).reshape(600, 2) == 35, np.inf, _walk()), fps=120.0,
             channels=np.array(["LeftUpLeg:Xrotation", "LeftLeg:Xrotation"]))
    msg = main_err(["periods", str(inf)], capsys)
    assert "inf.npz" in msg and "frame 17" in msg
    # an empty file list is a usage error
    proc = run("learn", "--out", str(out))
    assert proc.returncode == 2 and not out.exists()


def test_synth_bvh_needs_a_skeleton(tmp_path, capsys):
    files = [_npz(tmp_path, f"w{i}.npz", _walk(600, 120.0 + 7 * i)) for i in range(2)]
    model = tmp_path / "m.npz"
    assert main(["learn", *files, "--out", str(model), "--components", "1"]) == 0
    assert "skeleton" in main_err(["synth", str(model), "--out", str(tmp_path / "w.bvh")], capsys)
    assert not (tmp_path / "w.bvh").exists()
    assert main(["synth", str(model), "--out", str(tmp_path / "w.npz"), "--coeffs", "2"]) == 0
    assert "coeffs" in main_err(["synth", str(model), "--out", str(tmp_path / "x.npz"), "--coeffs", "a,b"], capsys)


def main_err(argv, capsys):
    assert main(argv) == 2
    return capsys.readouterr().err


def test_failure_leaves_an_existing_output_untouched(tmp_path, capsys):
    out = tmp_path / "model.npz"
    out.write_bytes(b"previous")
    short = _npz(tmp_path, "short.npz", _walk(130))
    assert main(["learn", short, "--out", str(out)]) == 2
    assert out.read_bytes() == b"previous"
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".tmp")] == []
