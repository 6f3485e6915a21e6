"""Benchmark of the tracker: speed, memory and accuracy on rendered footage.

Everything runs through the command line (``track`` then ``evaluate``), one
subprocess per run, as a user would:

    .venv/bin/python benchmarks/bench_track.py --footage DIR --model MODEL.npz \\
        [--seeds 5] [--particles 10000] [--speed 1000,10000,100000] [--repeats 3]
        [--compare REV] [--json OUT]

* speed: ``seconds_per_frame`` of the whole filter step (prior, posing, the
  terms, estimate, resampling) over the first ``--speed-frames`` frames at each
  N, and the peak resident memory of that track process (its own
  ``ru_maxrss``), the median of ``--repeats`` runs; with ``--compare REV`` the
  same runs of git revision REV (a temporary worktree), alternating with this
  code's, and the ratio;
* accuracy, mean ± std over the seeds at N = ``--particles``: the tracker with
  its defaults, each default term turned off in turn, the prior-only and
  no-model baselines, and the model bound (the PCA model fitted to the true
  angles with the true root; deterministic).

Results are appended to ``--json`` as they come (a stopped benchmark keeps
what it measured) and printed as a Markdown table at the end.

``--matrix`` runs the people matrix instead (``benchmarks/people_matrix.py``):
bodies × scales × headings × shadows rendered from held-out walks, each tracked
with the defaults and scored against the person's joints beside prior-only,
no-model, the model floor and the mismatch floor:

    .venv/bin/python benchmarks/bench_track.py --matrix --mocap A.bvh,B.bvh --clips DIR \
        --model MODEL.npz [--bodies cylinders,casual,dress] [--scales 0.9,1.0,1.1]
        [--headings 30,120,210,300] [--design full|half] [--frames 60] [--seeds 3] [--json OUT]
"""

import argparse
import json
import os
import shlex
import subprocess
import sys
import tempfile

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import people_matrix  # noqa: E402

#: (label, extra track arguments).
#: The defaults (ground, the root moved by the planted foot, silhouette, feet and head rows, temper 0.1)
#: were chosen on six tuning renderings of the walk (docs/TRACKING.md), not on the benchmark clips; each
#: ablation row turns one default off.
CONFIGS = (
    ("tracker (defaults)", []),
    ("prior-only baseline", ["--baseline", "prior-only"]),
    ("no-model baseline", ["--baseline", "no-model"]),
    ("  without ground", ["--no-ground"]),
    ("  without gait translation", ["--no-gait"]),
    ("  without silhouette", ["--no-silhouette"]),
    ("  without tempering (temper 1)", ["--temper", "1"]),
    ("paper's likelihood only (no options)", ["--no-ground", "--no-gait", "--no-silhouette", "--temper", "1"]),
    ("  without feet row", ["--no-feet-row"]),
    ("  without head row", ["--no-head-row"]),
)
#: Rows that are not tracking runs (older result files call the model bound "model floor").
BOUND_LABELS = ("model bound", "model floor")
METRICS = ("mpjpe_mm", "mpjpe_root_relative_mm", "angle_error_deg", "reprojection_px", "depth_error_mm",
           "tracking_fps")


def track_process(argv, root=ROOT):
    """Run ``python -m cyclic_motion ARGV`` from checkout ``root``; (completed process, its peak RSS in MB)."""
    code = ("import resource, runpy, sys; sys.argv = ['cyclic_motion'] + sys.argv[1:]\n"
            "try:\n    runpy.run_module('cyclic_motion', run_name='__main__')\n"
            "finally:\n    print('MAXRSS_KB', resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, file=sys.stderr)")
    # cwd is the checkout whose code runs (``python -m`` imports the package from there).
    proc = subprocess.run([sys.executable, "-c", code, *argv], cwd=root, capture_output=True, text=True)
    rss = [int(line.split()[1]) for line in proc.stderr.splitlines() if line.startswith("MAXRSS_KB")]
    return proc, (rss[-1] / 1024.0 if rss else float("nan"))


def _track(footage, model, out, particles, seed, extra, frames=None, root=ROOT):
    argv = ["track", footage, "--model", model, "--out", out, "--particles", str(particles), "--seed", str(seed),
            "--no-overlay", "--overwrite", "--quiet", *extra] + (["--frames", str(frames)] if frames else [])
    proc, rss = track_process(argv, root)
    if proc.returncode != 0:
        raise RuntimeError(f"track failed ({' '.join(argv)}):\n{proc.stderr}")
    return rss


def _evaluate(rdir, truth):
    with tempfile.NamedTemporaryFile(suffix=".json", delete=False) as fh:
        path = fh.name
    try:
        proc = subprocess.run([sys.executable, "-m", "cyclic_motion", "evaluate", rdir, truth, "--json", path],
                              cwd=ROOT, capture_output=True, text=True)
        if proc.returncode != 0:
            raise RuntimeError(proc.stderr)
        with open(path) as fh:
            return json.load(fh)
    finally:
        os.unlink(path)


def model_bound_row(footage, model_path):
    """Errors of the model fitted to the truth (the model bound), evaluated like a tracking result."""
    from cyclic_motion.core.evaluation import evaluate
    from cyclic_motion.core.model import CyclicMotionModel
    from cyclic_motion.core.model_bound import model_bound
    from cyclic_motion.core.truth import read_truth

    model = CyclicMotionModel.load(model_path)
    truth = read_truth(footage)
    joints, _ = model_bound(model, truth)
    fake = {"joints": joints, "joint_names": truth["joint_names"], "angles": truth["angles"],
            "channels": truth["channels"], "seconds_per_frame": 0.0}
    row = evaluate(fake, truth)
    row["angle_error_deg"] = float("nan")
    return row


def _checkout(rev, work):
    """A detached worktree of ``rev`` in ``work`` (removed by :func:`_drop_checkout`)."""
    path = os.path.join(work, f"rev_{rev}")
    subprocess.run(["git", "-C", ROOT, "worktree", "add", "--detach", path, rev], check=True, capture_output=True)
    return path


def _drop_checkout(path):
    subprocess.run(["git", "-C", ROOT, "worktree", "remove", "--force", path], capture_output=True)


def _commit(root):
    proc = subprocess.run(["git", "-C", root, "rev-parse", "--short", "HEAD"], capture_output=True, text=True)
    return proc.stdout.strip() or "unknown"


def speed_runs(args, work):
    """Seconds per frame and peak RSS at each N, median of ``--repeats`` runs, this code and ``--compare REV``.

    The two checkouts run alternately (this, REV, this, REV, ...) so that the machine's load
    falls on both alike; each row also gives the ratio of this code's median to REV's.
    """
    sizes = [int(v) for v in args.speed.split(",") if v]
    if not sizes:
        return []
    roots = [("this", ROOT)]
    if args.compare:
        roots.append((args.compare, _checkout(args.compare, work)))
    rows = []
    try:
        for n in sizes:
            times = {label: [] for label, _ in roots}
            rss = {label: [] for label, _ in roots}
            for k in range(args.repeats):
                for label, root in roots:
                    out = os.path.join(work, f"speed_{n}_{k}_{label}")
                    rss[label].append(_track(args.footage, args.model, out, n, 0, [], frames=args.speed_frames,
                                             root=root))
                    with np.load(os.path.join(out, "result.npz")) as z:
                        times[label].append(float(z["seconds_per_frame"]))
                        if label == "this":     # the sizes of this code's runs (REV's may differ)
                            limbs = len(z["limb_names"])
                            opts = json.loads(str(z["options"]))
                            points = opts.get("n_points", opts.get("points"))
            row = {"particles": n, "frames": args.speed_frames, "repeats": args.repeats, "commit": _commit(ROOT),
                   "seconds_per_frame": float(np.median(times["this"])), "runs": times["this"],
                   "peak_rss_mb": float(np.median(rss["this"])), "limbs": limbs, "points_per_limb": points}
            row["fps"] = 1.0 / row["seconds_per_frame"]
            if args.compare:
                ref = float(np.median(times[args.compare]))
                row.update(compare=args.compare, compare_seconds_per_frame=ref, compare_runs=times[args.compare],
                           compare_peak_rss_mb=float(np.median(rss[args.compare])),
                           ratio=row["seconds_per_frame"] / ref)
            rows.append(row)
            _print_speed(row)
    finally:
        for label, root in roots[1:]:
            _drop_checkout(root)
    return rows


def _print_speed(row):
    line = (f"N = {row['particles']}: {row['seconds_per_frame']:.3f} s/frame ({row['fps']:.1f} frames/s), "
            f"peak RSS {row['peak_rss_mb']:.0f} MB, {row['limbs']} limbs x {row['points_per_limb']} points")
    if "ratio" in row:
        line += (f"; {row['compare']}: {row['compare_seconds_per_frame']:.3f} s/frame "
                 f"({1.0 / row['compare_seconds_per_frame']:.1f} frames/s), "
                 f"peak RSS {row['compare_peak_rss_mb']:.0f} MB; ratio {row['ratio']:.2f} "
                 f"({1.0 / row['ratio']:.2f}x the frames/s)")
    print(line, flush=True)


def _save(path, data):
    if path:
        with open(path, "w") as fh:
            json.dump(data, fh, indent=2)


def _fmt(values):
    v = np.array([x for x in values if np.isfinite(x)])
    if v.size == 0:
        return "—"
    return f"{v.mean():.1f} ± {v.std(ddof=1):.1f}" if v.size > 1 else f"{v.mean():.1f}"


def _print(data):
    for row in data["speed"]:
        _print_speed(row)
    # From the runs themselves: a merged speed file (run with --seeds 0) must not relabel the table.
    seeds = max([len(v["runs"]) for k, v in data["accuracy"].items() if k not in BOUND_LABELS] or [0])
    print(f"\n{data['source']}: {data['frames']} frames {data['resolution'][0]}x{data['resolution'][1]}, "
          f"N = {data['particles']}, {seeds} seeds (mean ± std)\n")
    print("| run | " + " | ".join(METRICS) + " |")
    print("|---|" + "---|" * len(METRICS))
    order = [label for label, _ in CONFIGS] + list(BOUND_LABELS)
    for label in sorted(data["accuracy"], key=lambda k: order.index(k) if k in order else len(order)):
        runs = data["accuracy"][label]["runs"]
        print(f"| {label.strip()} | " + " | ".join(_fmt([r[k] for r in runs]) for k in METRICS) + " |")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--footage")
    ap.add_argument("--model", required=True)
    matrix = ap.add_argument_group("the people matrix (--matrix)")
    matrix.add_argument("--matrix", action="store_true", help="render and track bodies x scales x headings x shadows")
    matrix.add_argument("--mocap", help="held-out walks (comma-separated BVH files), used in turn")
    matrix.add_argument("--clips", help="directory of the rendered clips (reused when present)")
    matrix.add_argument("--bodies", default=",".join(people_matrix.BODIES))
    matrix.add_argument("--scales", default=",".join(str(s) for s in people_matrix.SCALES))
    matrix.add_argument("--headings", default=",".join(str(h) for h in people_matrix.HEADINGS))
    matrix.add_argument("--design", choices=("full", "half"), default="full")
    matrix.add_argument("--frames", type=int, default=60, help="frames per clip")
    matrix.add_argument("--baseline-seeds", type=int, help="seeds of prior-only, no-model and, on shadowed clips, "
                                                         "--no-shadows (default --seeds)")
    matrix.add_argument("--prior-seeds", type=int, help="seeds of prior-only (default --baseline-seeds)")
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--particles", type=int, default=10000)
    ap.add_argument("--speed", default="1000,10000,100000", help="particle counts of the speed runs ('' for none)")
    ap.add_argument("--speed-frames", type=int, default=10)
    ap.add_argument("--repeats", type=int, default=3, help="speed runs per N (the median is reported)")
    ap.add_argument("--compare", metavar="REV", help="also time this git revision, alternating with this code")
    ap.add_argument("--configs", default="", help="comma-separated indices into CONFIGS (default all)")
    ap.add_argument("--track-args", default="", metavar="ARGS",
                    help="more track arguments for every accuracy run, shell-quoted (e.g. '--ground-clearance 0.025')")
    ap.add_argument("--json", help="write (and update) the results here")
    ap.add_argument("--table", nargs="+", metavar="JSON",
                    help="only print the tables of saved results (later files' rows win)")
    args = ap.parse_args(argv)
    if args.matrix and args.table:
        with open(args.table[0]) as fh:
            data = json.load(fh)
        people_matrix.complete_clips(data, args.clips)
        people_matrix.print_matrix(data)
        return 0
    if args.matrix:
        if not (args.mocap and args.clips):
            ap.error("--matrix needs --mocap and --clips")
        args.argv = list(argv if argv is not None else sys.argv[1:])
        args.baseline_seeds = args.seeds if args.baseline_seeds is None else args.baseline_seeds
        work = tempfile.mkdtemp(prefix="bench_matrix_")

        def track(footage, model, out, particles, seed, extra):
            _track(footage, model, out, particles, seed, extra)

        data = people_matrix.run_matrix(args, ROOT, work, track, _evaluate, _save)
        data["commit"] = _commit(ROOT)
        _save(args.json, data)
        people_matrix.print_matrix(data)
        return 0
    if args.footage is None and not args.table:
        ap.error("--footage is needed (or --matrix, or --table)")
    if args.table:
        merged = {"speed": [], "accuracy": {}}
        for path in args.table:
            with open(path) as fh:
                part = json.load(fh)
            merged.update({k: v for k, v in part.items() if k not in ("speed", "accuracy")})
            merged["speed"] = part["speed"] or merged["speed"]
            merged["accuracy"].update(part["accuracy"])
        _print(merged)
        return 0
    from cyclic_motion.core.truth import read_truth

    truth = read_truth(args.footage)
    data = {"footage": os.path.abspath(args.footage), "source": str(truth["source"]), "commit": _commit(ROOT),
            "command": " ".join(["benchmarks/bench_track.py", *(argv if argv is not None else sys.argv[1:])]),
            "frames": int(len(truth["joints"])), "resolution": [int(v) for v in truth["resolution"]],
            "particles": args.particles, "seeds": args.seeds, "track_args": args.track_args, "speed": [],
            "accuracy": {}}
    work = tempfile.mkdtemp(prefix="bench_track_")
    data["speed"] = speed_runs(args, work)
    if data["speed"]:
        _save(args.json, data)
    chosen = [CONFIGS[int(i)] for i in args.configs.split(",")] if args.configs else CONFIGS
    for label, extra in chosen:
        rows = []
        for seed in range(args.seeds):
            out = os.path.join(work, f"acc_{len(data['accuracy'])}_{seed}")
            _track(args.footage, args.model, out, args.particles, seed, extra + shlex.split(args.track_args))
            rows.append(_evaluate(out, args.footage))
            print(f"{label.strip()} seed {seed}: " + ", ".join(f"{k} {rows[-1][k]:.1f}" for k in METRICS[:3]),
                  flush=True)
            data["accuracy"][label] = {"args": extra, "runs": rows}
            _save(args.json, data)
    data["accuracy"]["model bound"] = {"args": [], "runs": [model_bound_row(args.footage, args.model)]}
    _save(args.json, data)
    _print(data)
    return 0


if __name__ == "__main__":
    sys.exit(main())
