"""Benchmark of the tracker (issue 6): speed, memory and accuracy on rendered footage.

Everything runs through the command line (``track`` then ``evaluate``), one
subprocess per run, as a user would:

    .venv/bin/python benchmarks/bench_track.py --footage DIR --model MODEL.npz \\
        [--seeds 5] [--particles 10000] [--speed 1000,10000,100000] [--json OUT]

* speed: ``seconds_per_frame`` of the whole filter step (prior, posing,
  likelihood and extra terms, estimate, resampling) over the first
  ``--speed-frames`` frames at each N, and the peak resident memory of that
  track process (its own ``ru_maxrss``);
* accuracy, mean ± std over the seeds at N = ``--particles``: the tracker with
  every option on, each option turned off in turn, the prior-only and
  no-model baselines, and the model floor (the PCA model fitted to the true
  angles with the true root; deterministic).

Results are appended to ``--json`` as they come (a stopped benchmark keeps
what it measured) and printed as a Markdown table at the end.
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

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


def _track(footage, model, out, particles, seed, extra, frames=None):
    cmd = [sys.executable, "-m", "cyclic_motion", "track", footage, "--model", model, "--out", out,
           "--particles", str(particles), "--seed", str(seed), "--no-overlay", "--overwrite", "--quiet", *extra]
    if frames:
        cmd += ["--frames", str(frames)]
    code = ("import resource, runpy, sys; sys.argv = ['cyclic_motion'] + sys.argv[1:]\n"
            "try:\n    runpy.run_module('cyclic_motion', run_name='__main__')\n"
            "finally:\n    print('MAXRSS_KB', resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, file=sys.stderr)")
    proc = subprocess.run([sys.executable, "-c", code, *cmd[3:]], cwd=ROOT, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"track failed ({' '.join(cmd)}):\n{proc.stderr}")
    rss = [int(line.split()[1]) for line in proc.stderr.splitlines() if line.startswith("MAXRSS_KB")]
    return rss[-1] / 1024.0 if rss else float("nan")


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
        print(f"N = {row['particles']}: {row['seconds_per_frame']:.3f} s/frame ({row['fps']:.1f} frames/s), "
              f"peak RSS {row['peak_rss_mb']:.0f} MB, {row['limbs']} limbs x {row['points_per_limb']} points")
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
    ap.add_argument("--footage", required=True)
    ap.add_argument("--model", required=True)
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--particles", type=int, default=10000)
    ap.add_argument("--speed", default="1000,10000,100000", help="particle counts of the speed runs ('' for none)")
    ap.add_argument("--speed-frames", type=int, default=10)
    ap.add_argument("--configs", default="", help="comma-separated indices into CONFIGS (default all)")
    ap.add_argument("--json", help="write (and update) the results here")
    ap.add_argument("--table", nargs="+", metavar="JSON",
                    help="only print the tables of saved results (later files' rows win)")
    args = ap.parse_args(argv)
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
    data = {"footage": os.path.abspath(args.footage), "source": str(truth["source"]),
            "frames": int(len(truth["joints"])), "resolution": [int(v) for v in truth["resolution"]],
            "particles": args.particles, "seeds": args.seeds, "speed": [], "accuracy": {}}
    work = tempfile.mkdtemp(prefix="bench_track_")
    for n in [int(v) for v in args.speed.split(",") if v]:
        out = os.path.join(work, f"speed_{n}")
        tic = time.time()
        try:
            rss = _track(args.footage, args.model, out, n, 0, [], frames=args.speed_frames)
        except RuntimeError as exc:
            print(f"N = {n}: failed ({str(exc).splitlines()[-1]})", flush=True)
            continue
        with np.load(os.path.join(out, "result.npz")) as z:
            spf = float(z["seconds_per_frame"])
            opts = json.loads(str(z["options"]))
            limbs, points = len(z["limb_names"]), opts.get("n_points", opts.get("points"))
        data["speed"].append({"particles": n, "seconds_per_frame": spf, "fps": 1.0 / spf, "peak_rss_mb": rss,
                              "limbs": limbs, "points_per_limb": points, "wall_s": time.time() - tic})
        print(f"N = {n}: {spf:.3f} s/frame ({1 / spf:.1f} frames/s), peak RSS {rss:.0f} MB, "
              f"{limbs} limbs x {points} points", flush=True)
        _save(args.json, data)
    chosen = [CONFIGS[int(i)] for i in args.configs.split(",")] if args.configs else CONFIGS
    for label, extra in chosen:
        rows = []
        for seed in range(args.seeds):
            out = os.path.join(work, f"acc_{len(data['accuracy'])}_{seed}")
            _track(args.footage, args.model, out, args.particles, seed, extra)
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
