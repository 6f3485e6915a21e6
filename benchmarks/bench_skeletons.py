"""Learn -> render -> track on skeletons that are not CMU's, side by side with CMU's.

The shipped CMU walks are written in another library's layout (tools/bvh_layouts.py; ``lr``: a
static joint_Root above Hips, six channels on every joint, centimetres, _L/_R names), and the
whole command-line pipeline runs on them as a user would: ``learn`` on the subject-07 walks,
``render`` the held-out 02_01 walk, ``track`` it with the model and with the prior-only baseline
(``--baseline prior-only``), ``evaluate``. The same is run on the CMU files. Prints absolute and
root-relative MPJPE (mm), medians over the seeds, and the ratio to prior-only::

    python benchmarks/bench_skeletons.py --layouts cmu lr --seeds 0 1 2 --work /tmp/skeletons
    python benchmarks/bench_skeletons.py --render-seed 47 --azimuth 135 --distance 6.85 --work /tmp/skeletons_a
"""

import argparse
import json
import pathlib
import statistics
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
MOCAP = ROOT / "sample_scenes" / "mocap"
TRAIN = ("07_01", "07_02", "07_03", "07_06", "07_12")
HELD_OUT = "02_01"


def cli(*args):
    """Run ``python -m cyclic_motion`` and stop on failure."""
    proc = subprocess.run([sys.executable, "-m", "cyclic_motion", *map(str, args)], cwd=ROOT,
                          capture_output=True, text=True)
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(map(str, args[:2]))} failed: {proc.stderr.strip()}")
    return proc.stdout


def files(layout, work):
    """The training and held-out files of one layout."""
    if layout == "cmu":
        return [MOCAP / f"{n}.bvh" for n in TRAIN], MOCAP / f"{HELD_OUT}.bvh"
    sys.path.insert(0, str(ROOT))
    from tools.bvh_layouts import convert

    d = work / layout / "mocap"
    d.mkdir(parents=True, exist_ok=True)
    out = {}
    for n in TRAIN + (HELD_OUT,):
        out[n] = d / f"{n}.bvh"
        out[n].write_text(convert(MOCAP / f"{n}.bvh", layout, "cm"))
    return [out[n] for n in TRAIN], out[HELD_OUT]


def run_layout(layout, seeds, work, particles, render_args=()):
    base = work / layout
    base.mkdir(parents=True, exist_ok=True)
    train, held = files(layout, work)
    model = base / "model.npz"
    print(cli("learn", *train, "--out", model).strip())
    print(cli("render", held, "--out", base / "footage", "--overwrite", *render_args).strip().splitlines()[-1])
    rows = {"tracker": [], "prior-only": []}
    for seed in seeds:
        for label, extra in (("tracker", []), ("prior-only", ["--baseline", "prior-only"])):
            rdir = base / f"{label}_{seed}"
            cli("track", base / "footage", "--model", model, "--out", rdir, "--seed", seed, "--particles", particles,
                "--quiet", "--no-overlay", "--overwrite", *extra)
            cli("evaluate", rdir, base / "footage", "--json", rdir / "evaluation.json")
            e = json.loads((rdir / "evaluation.json").read_text())
            rows[label].append((e["mpjpe_mm"], e["mpjpe_root_relative_mm"]))
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--layouts", nargs="+", default=["cmu", "lr"], choices=["cmu", "lr", "mixamo"])
    ap.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    ap.add_argument("--particles", type=int, default=10000)
    ap.add_argument("--work", type=pathlib.Path, required=True, help="directory for the files made")
    ap.add_argument("--render-seed", type=int, help="render's --seed (default: render's)")
    ap.add_argument("--azimuth", type=float, help="render's --azimuth (default: render's)")
    ap.add_argument("--distance", type=float, help="render's --distance (default: render's)")
    args = ap.parse_args(argv)
    render_args = []
    for flag, value in (("--seed", args.render_seed), ("--azimuth", args.azimuth), ("--distance", args.distance)):
        if value is not None:
            render_args += [flag, value]
    results = {}
    for layout in args.layouts:
        results[layout] = run_layout(layout, args.seeds, args.work, args.particles, render_args)
    print(f"\nMPJPE absolute / root-relative (mm), median of seeds {args.seeds}, N = {args.particles}, "
          f"render {' '.join(map(str, render_args)) or 'defaults'}")
    print("| skeleton | tracker | prior-only | absolute ratio |\n|---|---|---|---|")
    for layout, rows in results.items():
        med = {k: [statistics.median(v[i] for v in rows[k]) for i in (0, 1)] for k in rows}
        ratios = [t[0] / p[0] for t, p in zip(rows["tracker"], rows["prior-only"])]
        print(f"| {layout} | {med['tracker'][0]:.1f} / {med['tracker'][1]:.1f} | "
              f"{med['prior-only'][0]:.1f} / {med['prior-only'][1]:.1f} | "
              f"{med['tracker'][0] / med['prior-only'][0]:.2f} (per seed {', '.join(f'{r:.2f}' for r in ratios)}) |")
    (args.work / "results.json").write_text(json.dumps(results, indent=2) + "\n")


if __name__ == "__main__":
    main()
