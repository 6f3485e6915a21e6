"""Batches that survive bad files: ``info``, ``periods``, ``learn`` and ``fill`` over many files,
one of them too short and one not a motion file. Exit 0 all processed, 1 some refused, 2 none."""

import json

import numpy as np
import pytest

from cyclic_motion.cli import main
from cyclic_motion.core.bvh import format_bvh, read_bvh
from cyclic_motion.core.model import CyclicMotionModel
from cyclic_motion.core.mocap_io import read_sequence, write_sequence

WALKS = ("07_01", "07_02", "07_03")


@pytest.fixture(scope="module")
def library(mocap_dir, tmp_path_factory):
    """Three CMU walks, a 130-frame walk at 120 fps (under one 138-frame cycle: too short even as a short take,
    which needs 1.15 cycles) and a garbage file."""
    d = tmp_path_factory.mktemp("library")
    good = [mocap_dir / f"{n}.bvh" for n in WALKS]
    short = d / "short.bvh"
    short.write_text(format_bvh(read_bvh(mocap_dir / "07_06.bvh").frames(0, 130)))
    garbage = d / "garbage.bvh"
    garbage.write_text("HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0\n")
    return [str(p) for p in good], str(short), str(garbage)


def stderr_lines(capsys):
    out = capsys.readouterr()
    return out.out.strip().splitlines(), out.err.strip().splitlines()


def test_learn_skips_the_short_and_the_bad_file_and_learns_from_the_rest(library, tmp_path, capsys):
    good, short, garbage = library
    model, report = tmp_path / "model.npz", tmp_path / "report.json"
    assert main(["learn", good[0], short, good[1], garbage, good[2], "--out", str(model), "--json", str(report)]) == 1
    out, err = stderr_lines(capsys)
    assert len(err) == 2  # the garbage file refused when read, the short one when its cycles are sought
    assert err[0].startswith(f"cyclic_motion learn: skipped {garbage}") and "OFFSET needs 3 numbers" in err[0]
    assert err[1].startswith(f"cyclic_motion learn: skipped {short}") and "shorter than 1.15 cycles" in err[1]
    assert len(out) == 1 and out[0].startswith("learnt ") and "of 3 file(s), 2 refused" in out[0]
    rep = json.loads(report.read_text())
    assert [r["file"] for r in rep["sequences"]] == good
    assert [r["file"] for r in rep["refused"]] == [garbage, short]
    # The same model as one learnt from the good files alone.
    alone = CyclicMotionModel().fit([read_sequence(p) for p in good])
    learnt = CyclicMotionModel.load(model)
    np.testing.assert_allclose(learnt.periods_, alone.periods_)
    np.testing.assert_allclose(learnt.mean_coef_, alone.mean_coef_, atol=1e-9)


def test_periods_and_info_report_the_rest(library, tmp_path, capsys):
    good, short, garbage = library
    out_json = tmp_path / "p.json"
    assert main(["periods", short, *good, "--json", str(out_json)]) == 1
    out, err = stderr_lines(capsys)
    assert len(err) == 1 and short in err[0] and "shorter than 1.15 cycles" in err[0]
    assert len(out) == 1 and "periods of 3 file(s)" in out[0] and "1 refused" in out[0]
    rows = json.loads(out_json.read_text())["sequences"]
    assert [r["file"] for r in rows] == good
    # info reads the short file (it is a valid file), refuses the garbage one
    assert main(["info", garbage, short, good[0]]) == 1
    out, err = stderr_lines(capsys)
    assert len(err) == 1 and garbage in err[0]
    assert len(out) == 3 and out[-1] == "read 2 file(s), 1 refused"
    # every file processed: exit 0 and a summary
    assert main(["info", *good]) == 0
    assert stderr_lines(capsys)[0][-1] == "read 3 file(s)"


def test_none_usable_is_exit_2_and_writes_nothing(library, tmp_path, capsys):
    _, short, garbage = library
    model = tmp_path / "model.npz"
    assert main(["learn", short, garbage, "--out", str(model)]) == 2
    out, err = stderr_lines(capsys)
    assert len(err) == 3 and "none of the 2 files could be used" in err[2] and out == []
    assert not model.exists()
    # a single bad input: its own error, one line
    assert main(["periods", short]) == 2
    _, err = stderr_lines(capsys)
    assert len(err) == 1 and "error:" in err[0] and "shorter than 1.15 cycles" in err[0]


def test_fill_many_files_into_a_directory(library, tmp_path, capsys):
    good, _, garbage = library
    model = tmp_path / "model.npz"
    assert main(["learn", *good, "--out", str(model)]) == 0
    capsys.readouterr()
    inputs = []
    for k, name in enumerate(("02_01", "07_12")):
        seq = read_bvh(good[0].replace("07_01", name))
        seq.angles[40 + k: 90 + k, :6] = np.nan
        path = tmp_path / f"{name}.npz"
        write_sequence(seq, path)
        inputs.append(path)
    out_dir = tmp_path / "filled"
    assert main(["fill", str(inputs[0]), garbage, str(inputs[1]), "--model", str(model), "--out", str(out_dir)]) == 1
    out, err = stderr_lines(capsys)
    assert len(err) == 1 and garbage in err[0]
    assert len(out) == 1 and out[0].startswith("filled 600 missing values in 2 file(s), 1 refused")
    for path in inputs:
        filled = read_sequence(out_dir / path.name)
        assert not np.isnan(filled.angles).any()
