"""The tracker's step against the machine's limits: its arithmetic and memory traffic at N particles,
this machine's measured bandwidth and float32 throughput, and how far the measured step is from both.

    .venv/bin/python benchmarks/bench_limit.py --footage DIR --model MODEL.npz [--particles 10000]
        [--frames 10] [--repeats 5]

Machine (medians of ``--repeats``, one thread and all of them):

* memory bandwidth: ``np.copyto`` of a 256 MB float32 array (read + write counted) and
  ``np.sum`` of it (read only);
* float32 arithmetic: ``a = a * b + c`` repeated over a 16 kB array (numba, in L1, vectorised,
  multiply and add unfused as in the kernels: 2 flops per element), and a 2048^3 float32 GEMM
  (BLAS's rate, for comparison: no stage of the step is a GEMM since the model's angles come
  from a phase table).

The step's work is counted from the tracker's own sizes (limbs L, points S, occlusion pairs, rim
points, outline samples, the model's feature and channel counts), per particle, with the flops of
the arithmetic as the kernels and numpy do it and the bytes every stage must move through memory
at least once (the frame's per-point samples and the previous frame's, the particle state, the
feet's samples of the foot contact); see docs/TRACKING.md "Speed". The measured step is the tracker's own
``seconds_per_frame`` (threads as the defaults) over ``--frames`` frames.
"""

import argparse
import os
import statistics
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)


def _median_seconds(fn, repeats):
    fn()
    times = []
    for _ in range(repeats):
        tic = time.perf_counter()
        fn()
        times.append(time.perf_counter() - tic)
    return statistics.median(times)


def _vector_rate(repeats):
    """float32 GFLOP/s of a vectorised multiply-add loop in L1 (one thread)."""
    import numba

    @numba.njit(nogil=True)
    def mul_add(a, reps):
        b, c = np.float32(0.999), np.float32(0.001)
        for _ in range(reps):
            for i in range(a.size):
                a[i] = a[i] * b + c

    a = np.ones(4096, np.float32)
    reps = 20000
    return 2 * a.size * reps / _median_seconds(lambda: mul_add(a, reps), repeats) / 1e9


def machine(repeats):
    """Bandwidth (GB/s) and float32 throughput (GFLOP/s) of this machine, one thread and all."""
    from threadpoolctl import threadpool_limits

    big = np.ones(64 * 2**20, np.float32)                   # 256 MB, far beyond the caches
    out = np.empty_like(big)
    n = 2048
    A, B = (np.random.default_rng(0).random((n, n), dtype=np.float32) for _ in range(2))

    found = {
        "copy_GBps": 2 * big.nbytes / _median_seconds(lambda: np.copyto(out, big), repeats) / 1e9,
        "read_GBps": big.nbytes / _median_seconds(lambda: big.sum(), repeats) / 1e9,
        "vector_GFLOPs_1thread": _vector_rate(repeats),
    }
    with threadpool_limits(1, user_api="blas"):
        found["sgemm_GFLOPs_1thread"] = 2 * n**3 / _median_seconds(lambda: A @ B, repeats) / 1e9
    found["sgemm_GFLOPs_all"] = 2 * n**3 / _median_seconds(lambda: A @ B, repeats) / 1e9
    found["cores"] = os.cpu_count()
    return found


def step_work(tracker):
    """Flops and bytes of one filter step at the tracker's N, by stage (a lower bound: each byte moved once).

    Returns
    -------
    dict of stage -> (flops, bytes)
    """
    geo, opt = tracker.geometry, tracker.options
    N, L, S = opt.particles, geo.n_limbs, geo.n_points
    lik = tracker.term("appearance").likelihood
    sil = tracker.term("silhouette")
    m_s = tracker.dynamics.angles_of.weights.shape[1]
    K = len(geo.kinematics.joints)
    feet_joints = len(tracker.dynamics.contact.kinematics.joints) if tracker.dynamics.contact is not None else 0
    rim_points = geo.rims.shape[0] * geo.rims.shape[1]
    n_out = sil.foreground.n_fg if sil is not None else 0
    body_points = geo.body_points(sil.stride) if sil is not None else 0
    P = int(geo.limb_points.sum())          # the surface points in use (wide limbs take fewer: fit_points)
    f4 = 4
    q = tracker.dynamics.sigma.size
    # root, rotation, coefficients, phase, speed, scale (float64); cached angles and the feet's two
    # contact candidates (float32) and their rows (int64)
    state_bytes = (3 + 9 + q + 3) * 8 + (m_s + 2 * 3) * f4 + 2 * 8
    feet_points = 2 * S if tracker.dynamics.contact is not None else 0
    work = {
        # angles: the q + 1 tabulated curves interpolated and weighed (4 flops each); angles written
        "model angles (table)": (4.0 * N * (q + 1) * m_s, N * m_s * f4),
        # FK: per joint 9 multiply-adds for the head, ~12 flops per channel turn (2-3 channels)
        "kinematics (blocks + feet)": (N * (K + feet_joints) * (18 + 3 * 12), N * (K + feet_joints) * 12 * f4),
        # each surface point: K[A|o] placement 18, two divisions, facing 6, bounds 4, bilinear 10,
        # residual 3; the frame's samples written (value, flag) and the previous frame's read
        "surface samples": (N * P * 43.0, N * P * 2 * (f4 + 1)),
        # every stride-th point: a clamped bilinear read of the distance map and its square
        "silhouette body side": (N * body_points * 14.0, 0),
        # outline: each sample against each limb's capsule, ~20 flops with a square root
        "silhouette outline": (N * n_out * L * 20.0, 0),
        # occlusion: each tested pair and axis point, ~25 flops with a division
        "occlusion": (N * len(lik.pairs[0]) * 25.0, 0),
        # eq. (5) per limb: cos a, sigma, an exponential (the logarithm once per particle)
        "likelihood per limb": (N * L * 60.0, N * L * (8 + 8)),
        # rims: placement 18 and a division per point
        "rims (ground, rows)": (N * rim_points * 22.0, 0),
        # foot contact: the feet's 2 S samples placed (18 flops) and written, read once for their lowest
        "feet samples (foot contact)": (N * feet_points * 18.0, N * feet_points * 3 * f4 * 2),
        # the state: read, written and copied on resampling
        "state, resampling": (N * 200.0, N * 3 * state_bytes),
    }
    return work


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--footage", required=True)
    ap.add_argument("--model", required=True)
    ap.add_argument("--particles", type=int, default=10000)
    ap.add_argument("--frames", type=int, default=10)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args(argv)
    from cyclic_motion.core.model import CyclicMotionModel
    from cyclic_motion.tracking.engine import Tracker
    from cyclic_motion.tracking.options import TrackerOptions
    from cyclic_motion.tracking.problem import load_problem

    hw = machine(args.repeats)
    model = CyclicMotionModel.load(args.model)
    options = TrackerOptions(particles=args.particles)
    problem = load_problem(args.footage, model, n_frames=args.frames + 1, noise=options.noise)
    with Tracker(problem, options) as tracker:
        for _ in tracker.run():
            pass
        measured = tracker.result()["seconds_per_frame"]
        work = step_work(tracker)
    flops = sum(f for f, _ in work.values())
    traffic = sum(b for _, b in work.values())
    print(f"machine: {hw['cores']} cores; memory {hw['copy_GBps']:.1f} GB/s copy, {hw['read_GBps']:.1f} GB/s read; "
          f"float32 {hw['vector_GFLOPs_1thread']:.1f} GFLOP/s vectorised multiply-add (one thread), "
          f"GEMM {hw['sgemm_GFLOPs_1thread']:.0f} GFLOP/s one thread, {hw['sgemm_GFLOPs_all']:.0f} all")
    print(f"one step at N = {args.particles}, surface points in use per limb at the last estimate: "
          f"{tracker.geometry.limb_points.tolist()}:")
    for stage, (f, b) in work.items():
        print(f"  {stage:28s} {f / 1e6:8.1f} MFLOP {b / 1e6:8.1f} MB")
    print(f"  {'total':28s} {flops / 1e6:8.1f} MFLOP {traffic / 1e6:8.1f} MB")
    cores = hw["cores"] or 1
    # Every stage at best at the vectorised multiply-add rate, on every core.
    t_flops = flops / (cores * hw["vector_GFLOPs_1thread"] * 1e9)
    t_bytes = traffic / (hw["copy_GBps"] * 1e9)
    limit = max(t_flops, t_bytes)
    print(f"limit: arithmetic {1e3 * t_flops:.1f} ms, memory {1e3 * t_bytes:.1f} ms per step "
          f"({1 / limit:.0f} frames/s); measured {1e3 * measured:.1f} ms ({1 / measured:.1f} frames/s), "
          f"{measured / limit:.1f} x the limit")
    return 0


if __name__ == "__main__":
    sys.exit(main())
