"""Benchmark of the automatic start (the walker search) against the truth's frame-0 start.

    .venv/bin/python benchmarks/bench_auto_init.py CLIP_DIR [CLIP_DIR ...] --model MODEL.npz \\
        [--seeds 3] [--particles 2000] [--frames 60] [--json OUT]
    .venv/bin/python benchmarks/bench_auto_init.py --table benchmarks/results/auto_init_*.json

Each clip is rendered footage of a subject the model was not learnt from
(``render``, headings every 45 degrees by ``--azimuth``). Per clip and seed,
through the command line as a user would: ``track`` from the truth's frame-0
pose, and ``track --auto-init`` (the truth's pose is not read), each then
``evaluate``. Printed per clip (mean over seeds):

* MPJPE (absolute, mm) from the truth's start and from the automatic start,
  and whether the automatic one is within the target 1.25 x + 20 mm;
* the heading error at the start (degrees, the search's ``init_heading``
  against the truth's frame-0 root heading);
* whether a left/right swap lasts beyond the first cycle: after the first
  cycle, the tracked joints are nearer the truth's with left and right
  exchanged than the truth's own in most frames;
* the search's seconds (``init_seconds``, wall clock, and ``init_cpu_seconds``, the
  process's CPU time: on a shared machine the wall clock includes waiting for a core).
"""

import argparse
import json
import os
import sys
import tempfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.dirname(HERE))

from bench_track import _evaluate, _track  # noqa: E402  (the same runs as the tracker's benchmark)


def swapped(joints, names):
    """``joints`` (F, 15, 3) with left and right exchanged."""
    names = [str(n) for n in names]
    other = [names.index(n.replace("left", "@").replace("right", "left").replace("@", "right")) for n in names]
    return joints[:, other]


def swap_lasts(result, truth_dir):
    """True when after the first cycle most frames are nearer the truth with left and right exchanged."""
    with np.load(os.path.join(result, "result.npz")) as r, np.load(os.path.join(truth_dir, "truth.npz")) as t:
        est, names = r["joints"], r["joint_names"]
        speed = float(np.nanmedian(r["speed"]))
        truth = t["joints"][: len(est)]
    first = int(np.ceil(1.0 / speed)) if speed > 0 else len(est)
    if first >= len(est):
        return False
    own = np.linalg.norm(est[first:] - truth[first:], axis=2).mean(axis=1)
    other = np.linalg.norm(est[first:] - swapped(truth, names)[first:], axis=2).mean(axis=1)
    return bool(np.mean(other < own) > 0.5)


def truth_heading(truth_dir):
    """Heading (degrees) of the truth's frame-0 root, as :func:`~cyclic_motion.tracking.walker_search.heading_of`."""
    from cyclic_motion.core.rotations import euler_to_matrix
    from cyclic_motion.tracking.walker_search import heading_of

    with np.load(os.path.join(truth_dir, "truth.npz")) as t:
        return heading_of(euler_to_matrix(t["root_rotation"][0], str(t["rotation_order"])))


def run_clip(clip, model, seeds, particles, work, frames=None):
    rows = []
    for seed in range(seeds):
        row = {"clip": os.path.basename(os.path.normpath(clip)), "seed": seed}
        for label, extra in (("truth", []), ("auto", ["--auto-init"])):
            out = os.path.join(work, f"{row['clip']}_{label}_{seed}")
            _track(clip, model, out, particles, seed, extra, frames=frames)
            row[f"{label}_mpjpe_mm"] = _evaluate(out, clip)["mpjpe_mm"]
            if label == "auto":
                with np.load(os.path.join(out, "result.npz")) as r:
                    heading, seconds = float(r["init_heading"]), float(r["init_seconds"])
                    row["search_cpu_seconds"] = float(r["init_cpu_seconds"])
                row["heading_error_deg"] = abs((heading - truth_heading(clip) + 180) % 360 - 180)
                row["search_seconds"] = seconds
                row["swap_lasts"] = swap_lasts(out, clip)
        rows.append(row)
        print(json.dumps(row), flush=True)
    return rows


def summary(rows):
    """Per clip: means over seeds and the target's verdict; the Markdown table's lines."""
    lines = ["| clip | MPJPE from truth (mm) | from auto start (mm) | within 1.25x + 20 | heading error (deg) "
             "| swap lasts | search (s) | search CPU (s) |", "|---|---|---|---|---|---|---|---|"]
    clips = sorted({r["clip"] for r in rows})
    within = 0
    for c in clips:
        rs = [r for r in rows if r["clip"] == c]
        t = np.mean([r["truth_mpjpe_mm"] for r in rs])
        a = np.mean([r["auto_mpjpe_mm"] for r in rs])
        ok = a <= 1.25 * t + 20
        within += ok
        he = [r["heading_error_deg"] for r in rs]
        lines.append(f"| {c} | {t:.0f} ± {np.std([r['truth_mpjpe_mm'] for r in rs]):.0f} | {a:.0f} ± "
                     f"{np.std([r['auto_mpjpe_mm'] for r in rs]):.0f} | {'yes' if ok else 'no'} | "
                     f"{np.mean(he):.1f} (max {np.max(he):.1f}) | {sum(r['swap_lasts'] for r in rs)}/{len(rs)} | "
                     f"{np.median([r['search_seconds'] for r in rs]):.1f} | "
                     f"{np.median([r['search_cpu_seconds'] for r in rs]):.1f} |")
    lines.append(f"\nwithin target on {within} of {len(clips)} clips; heading error ≤ 20° in "
                 f"{sum(r['heading_error_deg'] <= 20 for r in rows)} of {len(rows)} runs; search median "
                 f"{np.median([r['search_seconds'] for r in rows]):.1f} s, max {np.max([r['search_seconds'] for r in rows]):.1f} s")
    return lines


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("clips", nargs="*", metavar="CLIP_DIR")
    ap.add_argument("--model")
    ap.add_argument("--table", nargs="+", metavar="JSON", help="reprint the table of saved runs")
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--particles", type=int, default=2000)
    ap.add_argument("--frames", type=int, default=60, help="track the first N frames of each clip")
    ap.add_argument("--json", metavar="OUT")
    args = ap.parse_args(argv)
    if args.table:
        rows = [r for path in args.table for r in json.load(open(path))]
        print("\n".join(summary(rows)))
        return 0
    if not args.clips or not args.model:
        ap.error("give the clips and --model (or --table)")
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench-auto-") as work:
        for clip in args.clips:
            rows += run_clip(clip, os.path.abspath(args.model), args.seeds, args.particles, work, args.frames)
            if args.json:
                with open(args.json, "w") as fh:
                    json.dump(rows, fh, indent=1)
    print("\n".join(summary(rows)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
