"""Learning a run model from the CMU runs 09_01-09_10 (short takes, 1.4-1.7 cycles each).

Run from the repository root, with the directory holding the CMU BVH files::

    .venv/bin/python benchmarks/bench_runs.py --mocap DIR [--plot-dir PLOTS] [--out MODEL.npz] [--repeats 3]

It runs ``learn`` through the command line's own entry point on the runs that
are present, and prints

1. per run: frames, the period of ``learn`` (eq. (1) read with the joint curve of
   the runs, ``core/joint_period.py``), how it was found, the cycles the clip
   holds, and the independent estimate from the swing-phase knee-flexion peaks
   (``period.knee_event_period``: with one peak per leg, the two legs' peaks
   half a cycle apart), with the difference;
2. the model: runs taking part, components, explained variance, FPCA
   iterations and convergence, and the median learning time of ``--repeats``
   runs of the command.

``--plot-dir`` writes Figure 1's two plots for the runs (``stn.png``,
``aligned.png``).

3. with ``--runner FOOTAGE`` (rendered footage of a run the model has not
   seen, ``render RUN.bvh --fps 60``; several allowed): the run model tracks
   it through the command line at N = ``--particles``, seeds 0 to
   ``--seeds`` - 1, with the defaults (the flight phase on) and prior-only,
   and prints absolute and pelvis-relative MPJPE (median over the seeds),
   the model bound, and the targets' ratios (absolute against prior-only's,
   pelvis-relative minus the bound).
"""

import argparse
import json
import os
import sys
import tempfile
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, REPO)

from cyclic_motion.cli import main  # noqa: E402
from cyclic_motion.core.errors import CyclicMotionError  # noqa: E402
from cyclic_motion.core.mocap_io import read_sequence  # noqa: E402
from cyclic_motion.core.period import knee_event_period  # noqa: E402

RUNS = [f"09_{i:02d}" for i in range(1, 11)]


def track_runner(footage, model, particles, seeds):
    """Median absolute / pelvis-relative MPJPE (mm) of the defaults and prior-only over the seeds, and the bound."""
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    from bench_track import _evaluate, _track, model_bound_row

    rows = {}
    with tempfile.TemporaryDirectory() as tmp:
        for label, extra in (("defaults", []), ("prior-only", ["--baseline", "prior-only"])):
            runs = []
            for seed in range(seeds):
                out = os.path.join(tmp, f"{label}_{seed}")
                _track(footage, model, out, particles, seed, extra)
                e = _evaluate(out, footage)
                runs.append((e["mpjpe_mm"], e["mpjpe_root_relative_mm"]))
            rows[label] = np.median(np.array(runs), axis=0), np.array(runs)
    bound = model_bound_row(footage, model)
    return rows, bound["mpjpe_root_relative_mm"]


def print_runner(footage, rows, bound, particles, seeds):
    """One block of the runner table (see the module docstring, 3)."""
    (d_abs, d_rel), d_runs = rows["defaults"]
    (p_abs, p_rel), p_runs = rows["prior-only"]
    print(f"-- {footage} (N = {particles}, seeds 0-{seeds - 1}) --")
    for label, (a, r), runs in (("defaults", (d_abs, d_rel), d_runs), ("prior-only", (p_abs, p_rel), p_runs)):
        per = " ".join(f"{x:.0f}/{y:.0f}" for x, y in runs)
        print(f"{label:12s} absolute {a:7.1f} mm  pelvis-relative {r:6.1f} mm   per seed {per}")
    print(f"{'model bound':12s} pelvis-relative {bound:6.1f} mm")
    print(f"absolute / prior-only {d_abs / p_abs:.2f} (target <= 0.6); pelvis-relative - bound {d_rel - bound:+.1f} mm"
          " (target <= +20)")


def main_bench(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--mocap", required=True, metavar="DIR", help="directory with 09_01.bvh ... 09_10.bvh")
    parser.add_argument("--plot-dir", metavar="DIR", help="write Figure 1 (stn.png, aligned.png) for the runs here")
    parser.add_argument("--out", metavar="MODEL.npz", help="keep the run model here")
    parser.add_argument("--repeats", type=int, default=3, help="learning runs timed (median)")
    parser.add_argument("--runner", nargs="*", default=[], metavar="FOOTAGE",
                        help="rendered footage of held-out runs to track with the run model")
    parser.add_argument("--particles", type=int, default=10000)
    parser.add_argument("--seeds", type=int, default=3)
    args = parser.parse_args(argv)
    files = [os.path.join(args.mocap, f"{n}.bvh") for n in RUNS]
    files = [f for f in files if os.path.exists(f)]
    if not files:
        sys.exit(f"no CMU runs 09_01-09_10 in {args.mocap}")
    with tempfile.TemporaryDirectory() as tmp:
        model = os.path.abspath(args.out) if args.out else os.path.join(tmp, "run.npz")
        report = os.path.join(tmp, "report.json")
        seconds = []
        for r in range(max(1, args.repeats)):
            extra = ["--plot-dir", args.plot_dir] if (args.plot_dir and r == 0) else []
            t = time.perf_counter()
            code = main(["learn", *files, "--out", model, "--json", report, *extra])
            seconds.append(time.perf_counter() - t)
            if code != 0:
                sys.exit(f"learn failed (exit {code})")
        with open(report) as fh:
            rep = json.load(fh)
        tracked = [(f, *track_runner(os.path.abspath(f), model, args.particles, args.seeds)) for f in args.runner]
    print(f"== Run model from the CMU runs ({len(files)} of {len(RUNS)} present) ==")
    print(f"{'run':7s} {'frames':>6s} {'period':>8s} {'method':>16s} {'cycles':>6s} {'knee':>8s} {'diff':>6s}")
    diffs = []
    for row in rep["sequences"]:
        seq = read_sequence(row["file"])
        try:
            knee = knee_event_period(seq.angles, seq.channels, seq.fps)
        except CyclicMotionError:
            knee = float("nan")
        diffs.append(row["period"] - knee)
        print(f"{os.path.basename(row['file'])[:-4]:7s} {seq.n_frames:6d} {row['period']:8.2f} "
              f"{row['period_method']:>16s} {seq.n_frames / row['period']:6.2f} {knee:8.2f} {diffs[-1]:+6.2f}")
    diffs = np.abs(np.array(diffs))
    ok = diffs[np.isfinite(diffs)]
    m = rep["model"]
    print(f"period vs knee-flexion peaks: median |diff| {np.median(ok):.2f} frames, max {ok.max():.2f}, "
          f"within +-2: {int((ok <= 2).sum())}/{ok.size}, within +-3: {int((ok <= 3).sum())}/{ok.size}")
    print(f"runs taking part: {len(rep['sequences'])}/{len(RUNS)}; {m['n_components']} components, "
          f"{100 * sum(m['explained_variance_ratio'][:m['n_components']]):.1f} % of the variance; FPCA "
          f"{'converged' if m['converged'] else 'NOT converged'} in {m['iterations']} iterations; alignment "
          f"{m['alignment_iterations']} iterations")
    print(f"learn (command, {len(seconds)} runs): median {np.median(seconds):.2f} s")
    if tracked:
        print("== Tracking held-out runners with the run model ==")
    for footage, rows, bound in tracked:
        print_runner(footage, rows, bound, args.particles, args.seeds)


if __name__ == "__main__":
    main_bench()
