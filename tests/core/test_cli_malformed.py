"""A table of malformed inputs for every bpy-free command: exit 2, one line on stderr
naming the problem, no traceback, and no output written."""

import pathlib
import subprocess
import sys

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
GOOD = ROOT / "sample_scenes" / "mocap" / "07_01.bvh"


def make_inputs(d):
    """Write the malformed files; return name -> path."""
    text = GOOD.read_text()
    files = {
        "garbage.bvh": bytes(np.random.default_rng(1).integers(0, 256, 4000, dtype=np.uint8)),
        "truncated.bvh": text[: len(text) // 2].encode(),
        "wrongcount.bvh": (text[:-1] + " 3.0\n").encode(),
        "nonnumeric.bvh": text.replace("\n", "\nabc ", 1).encode() if False else
        (text[: text.rindex("\n", 0, -1)] + "\nabc" + text[text.rindex("\n", 0, -1) + 4:]).encode(),
        "empty.bvh": b"",
        "garbage.npz": b"PK\x03\x04garbage",
        "notes.txt": b"hello",
    }
    out = {}
    for name, data in files.items():
        (d / name).write_bytes(data)
        out[name] = d / name
    np.savez(d / "pickled.npz", angles=np.array([object()], dtype=object), channels=np.array(["A:Xrotation"]), fps=30)
    out["pickled.npz"] = d / "pickled.npz"
    np.savez(d / "inf.npz", angles=np.array([[0.0], [np.inf]]), channels=np.array(["A:Xrotation"]), fps=30)
    out["inf.npz"] = d / "inf.npz"
    np.savez(d / "oldmodel.npz", schema_version=0, mean=np.zeros((2, 3)))
    out["oldmodel.npz"] = d / "oldmodel.npz"
    out["missing.bvh"] = d / "does-not-exist.bvh"
    return out


CASES = [
    ("info", "garbage.bvh", "binary"),
    ("info", "truncated.bvh", "truncated"),
    ("info", "wrongcount.bvh", "values, the hierarchy has 96 channels"),
    ("info", "nonnumeric.bvh", "non-numeric"),
    ("info", "empty.bvh", "empty file"),
    ("info", "garbage.npz", "not a valid NPZ"),
    ("info", "pickled.npz", "pickles"),
    ("info", "inf.npz", "infinite value at frame 1"),
    ("info", "notes.txt", "unsupported file type"),
    ("info", "missing.bvh", "file not found"),
    ("periods", "garbage.bvh", "binary"),
    ("periods", "truncated.bvh", "truncated"),
    ("learn", "nonnumeric.bvh", "non-numeric"),
    ("learn", "missing.bvh", "file not found"),
    ("synth", "oldmodel.npz", "schema version 0"),
    ("synth", "garbage.npz", "model"),
    ("fill", "garbage.bvh", "garbage.bvh: not a valid model file (no zip signature)"),
    ("synth", "notes.txt", "no zip signature"),
]


def argv(command, path, out):
    if command in ("info", "periods"):
        return [command, str(path), "--json", str(out)]
    if command == "learn":
        return [command, str(path), "--out", str(out)]
    if command == "synth":
        return [command, str(path), "--out", str(out)]
    if command == "fill":
        return [command, str(path), "--model", str(path), "--out", str(out)]
    raise AssertionError(command)


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    return make_inputs(tmp_path_factory.mktemp("bad"))


@pytest.mark.parametrize("command, name, message", CASES, ids=[f"{c}-{n}" for c, n, _ in CASES])
def test_malformed_input(inputs, tmp_path, command, name, message):
    out = tmp_path / ("out.json" if command in ("info", "periods") else "out.npz")
    run = subprocess.run([sys.executable, "-m", "cyclic_motion", *argv(command, inputs[name], out)],
                         capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert run.returncode == 2, run.stderr
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in run.stderr, run.stderr
    assert message in lines[0], lines[0]
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_debug_shows_the_traceback(inputs, tmp_path):
    run = subprocess.run([sys.executable, "-m", "cyclic_motion", "--debug", "info", str(inputs["garbage.bvh"])],
                         capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert run.returncode != 0 and "Traceback" in run.stderr
