"""Time from starting ``track`` to its first tracked frame, cold (no numba cache) and warm.

    .venv/bin/python benchmarks/bench_startup.py --footage DIR --model MODEL.npz [--particles 10000] [--runs 3]

Each run is a fresh ``python -m cyclic_motion track`` process (imports, reading the model and
the footage, the background, the initial cloud, numba's compile or cache load), timed until it
prints frame 1's progress line. Cold runs use an empty ``NUMBA_CACHE_DIR``; warm runs reuse it.
Medians are printed.
"""

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def time_to_first_frame(footage, model, particles, cache_dir, out):
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    tic = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "cyclic_motion", "track", footage, "--model", model, "--out", out,
                             "--particles", str(particles), "--frames", "3", "--no-overlay", "--overwrite"],
                            cwd=ROOT, env=env, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True)
    first = None
    for line in proc.stderr:
        if first is None and line.startswith("frame 1/"):
            first = time.perf_counter() - tic
    if proc.wait() != 0 or first is None:
        raise RuntimeError("track failed")
    return first


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--footage", required=True)
    ap.add_argument("--model", required=True)
    ap.add_argument("--particles", type=int, default=10000)
    ap.add_argument("--runs", type=int, default=3)
    args = ap.parse_args(argv)
    cold, warm = [], []
    with tempfile.TemporaryDirectory() as work:
        for k in range(args.runs):
            cache = os.path.join(work, f"cache{k}")
            os.makedirs(cache)
            out = os.path.join(work, "out")
            cold.append(time_to_first_frame(args.footage, args.model, args.particles, cache, out))
            warm.append(time_to_first_frame(args.footage, args.model, args.particles, cache, out))
    print(f"time to the first tracked frame at N = {args.particles}: cold {statistics.median(cold):.2f} s "
          f"(runs {', '.join(f'{v:.2f}' for v in cold)}), warm {statistics.median(warm):.2f} s "
          f"(runs {', '.join(f'{v:.2f}' for v in warm)})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
