"""Benchmark of the learning core against simple baselines (issue 3).

Run from the repository root::

    .venv/bin/python benchmarks/bench_learn.py            # everything (~2-3 min)
    .venv/bin/python benchmarks/bench_learn.py --quick    # fewer seeds

Prints, side by side:

1. Period error (frames): synthetic gait-like signals with known fractional
   periods at 0/20/40 % missing entries (3.5-6 cycles; and 5000 frames), and agreement on real CMU walks with
   an independent estimate (least-squares spacing of swing-phase knee-flexion
   peaks of both legs), for eq. (1) (ours), the autocorrelation peak and the
   summed Lomb-Scargle periodogram (scipy.signal.lombscargle).
2. Imputation RMSE (degrees) on masked entries of real CMU walks (random
   entries and one contiguous gap per channel, 10-40 %): ours (``fill`` with a
   model learnt from the other shipped walks), linear interpolation, a naive
   periodic fill (each channel's own mean cycle at its period), and hard-impute
   (the same cycle design matrix, iterative rank-q SVD without the Fourier step).
3. Time and peak memory of learning at the paper's scale: 20 sequences x 5000
   frames x 19 angles, 20 % missing (synthetic), median of several runs.

Medians over files and seeds are quoted; held-out CMU walks (the cgspeed BVH
files named in ``HELD_OUT``) are read from the folder named by the environment
variable ``CYCLIC_MOTION_CMU`` when it is set, and skipped otherwise.
"""

import argparse
import os
import resource
import sys
import time
import tracemalloc

# One BLAS thread: on this 2-core shared machine OpenBLAS threads on matrices of
# this size contend with the other process and make learning 1.5-2.5x slower.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from scipy.signal import lombscargle  # noqa: E402

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, REPO)

from cyclic_motion.core import fourier  # noqa: E402
from cyclic_motion.core.errors import CyclicMotionError  # noqa: E402
from cyclic_motion.core.fpca import dissect  # noqa: E402
from cyclic_motion.core.mocap_io import read_sequence  # noqa: E402
from cyclic_motion.core.model import CyclicMotionModel  # noqa: E402
from cyclic_motion.core.period import default_period_range, estimate_period  # noqa: E402
from cyclic_motion.core.period import knee_event_period as _knee_event_period  # noqa: E402
from cyclic_motion.core.sequence import MotionSequence  # noqa: E402

SHIPPED = ["07_01", "07_02", "07_03", "07_06", "07_12", "02_01"]
HELD_OUT_DIR = os.environ.get("CYCLIC_MOTION_CMU", "")
#: held-out CMU walks (subjects 02, 03, 05, 07); 03_01 is on uneven terrain
HELD_OUT = ["02_02", "03_01", "05_01", "07_04", "07_05", "07_07", "07_08", "07_09", "07_10", "07_11"]


# ----------------------------------------------------------------- baselines
def _parabolic(y, i):
    if 0 < i < len(y) - 1:
        a, b, c = y[i - 1], y[i], y[i + 1]
        d = a - 2 * b + c
        if d < 0:
            return i + 0.5 * (a - c) / d
    return float(i)


def autocorrelation_period(angles, fps):
    """Highest peak of the mask-normalised autocorrelation summed over angles."""
    lo, hi = default_period_range(fps)
    n = angles.shape[0]
    valid = ~np.isnan(angles)
    x = np.where(valid, angles - np.nanmean(angles, axis=0), 0.0)
    keep = x.std(axis=0) > 1e-9
    x, w = x[:, keep], valid[:, keep].astype(float)
    size = 2 * n
    fx, fw = np.fft.rfft(x, size, axis=0), np.fft.rfft(w, size, axis=0)
    rxx = np.fft.irfft(fx * np.conj(fx), size, axis=0)[:n]
    rww = np.fft.irfft(fw * np.conj(fw), size, axis=0)[:n]
    with np.errstate(invalid="ignore", divide="ignore"):
        r = (rxx / np.maximum(rww, 1)) / (rxx[0] / np.maximum(rww[0], 1))
    total = np.nansum(r, axis=1)
    lags = np.arange(n)
    ok = (lags >= lo) & (lags <= min(hi, 2 * n / 3))
    i = int(np.flatnonzero(ok)[np.argmax(total[ok])])
    return _parabolic(total, i)


def lomb_scargle_period(angles, fps):
    """Peak of the normalised Lomb-Scargle periodogram summed over angles."""
    lo, hi = default_period_range(fps)
    periods = np.arange(lo, min(hi, 2 * angles.shape[0] / 3), 0.25)
    freqs = 2 * np.pi / periods
    total = np.zeros(periods.size)
    t = np.arange(angles.shape[0], dtype=float)
    for a in range(angles.shape[1]):
        ok = ~np.isnan(angles[:, a])
        y = angles[ok, a]
        if ok.sum() < 10 or np.ptp(y) < 1e-9:
            continue
        total += lombscargle(t[ok], y - y.mean(), freqs, normalize=True)
    return _parabolic(total, int(np.argmax(total))) * 0.25 + lo


def knee_event_period(seq):
    return _knee_event_period(seq.angles, seq.channels, seq.fps)


def linear_fill(z):
    out = z.copy()
    t = np.arange(z.shape[0])
    for a in range(z.shape[1]):
        ok = ~np.isnan(z[:, a])
        if ok.any() and not ok.all():
            out[:, a] = np.interp(t, np.flatnonzero(ok), z[ok, a])
    return out


def periodic_fill(z, period):
    """Each channel's own mean cycle (folded at its period), read at the gaps' phases."""
    out = linear_fill(z)
    n_bins = int(round(period))
    bins = np.minimum((np.mod(np.arange(z.shape[0]), period) / period * n_bins).astype(int), n_bins - 1)
    for a in range(z.shape[1]):
        ok = ~np.isnan(z[:, a])
        if ok.all() or not ok.any():
            continue
        s = np.bincount(bins[ok], z[ok, a], n_bins)
        c = np.bincount(bins[ok], minlength=n_bins)
        mean = np.where(c > 0, s / np.maximum(c, 1), np.nan)
        fill = mean[bins]
        use = ~ok & ~np.isnan(fill)
        out[use, a] = fill[use]
    return out


def hard_impute_fill(z, train_cycles, period, offset, q, n_samples=64, tol=1e-6, max_iter=2000):
    """Iterative rank-q SVD of the grid design matrix (no Fourier step), read back at the frames."""
    target = dissect(z, period, offset, n_samples, max_gap=3)
    keep = (~np.isnan(target)).mean(axis=(1, 2)) >= 0.25
    rows = np.flatnonzero(keep)
    x = np.concatenate([train_cycles, target[keep]]).reshape(len(train_cycles) + keep.sum(), -1)
    obs = ~np.isnan(x)
    col = np.nanmean(np.where(obs, x, np.nan), axis=0)
    x = np.where(obs, x, np.nan_to_num(col)[None])
    prev = np.inf
    for _ in range(max_iter):
        mu = x.mean(axis=0)
        u, s, vt = np.linalg.svd(x - mu, full_matrices=False)
        x4 = (u[:, :q] * s[:q]) @ vt[:q] + mu
        x[~obs] = x4[~obs]
        r = np.linalg.norm((x - x4)[obs])
        if prev - r <= tol * prev:
            break
        prev = r
    cyc = x[len(train_cycles):].reshape(len(rows), z.shape[1], n_samples)
    out = linear_fill(z)
    t = np.arange(z.shape[0])
    k = np.floor((t - offset) / period).astype(int) + 1  # dissect's row of frame t
    pos = np.mod((t - offset) / period, 1.0) * n_samples
    j0 = np.floor(pos).astype(int) % n_samples
    j1 = (j0 + 1) % n_samples
    w = pos - np.floor(pos)
    where = {r: i for i, r in enumerate(rows)}
    for frame in np.flatnonzero(np.isnan(z).any(axis=1)):
        i = where.get(k[frame])
        if i is None:
            continue
        # phase sample n_samples of one cycle is sample 0 of the next; periodic interpolation inside the row
        val = (1 - w[frame]) * cyc[i, :, j0[frame]] + w[frame] * cyc[i, :, j1[frame]]
        miss = np.isnan(z[frame])
        out[frame, miss] = val[miss]
    return out


# --------------------------------------------------------------- synthetic
def gait_signal(n_frames, period, rng, m=19, noise=0.05, missing=0.0):
    phase = np.arange(n_frames) / period
    cols = []
    for _ in range(m):
        amp = rng.uniform(0.2, 1.0, 3) * np.array([1.0, 0.6, 0.3])
        ph = rng.uniform(0, 2 * np.pi, 3)
        cols.append(sum(amp[h] * np.sin(2 * np.pi * (h + 1) * phase + ph[h]) for h in range(3)))
    z = np.column_stack(cols) + noise * rng.standard_normal((n_frames, m))
    z[rng.random(z.shape) < missing] = np.nan
    return z


def paper_scale_sequences(seed, n_seq=20, n_frames=5000, m=19, missing=0.2, nf=20, q=4):
    rng = np.random.default_rng(seed)
    decay = np.exp(-np.arange(nf) / 4.0)
    mean = rng.standard_normal((m, nf)) * decay * 0.3
    comps = np.linalg.qr(rng.standard_normal((m * nf, q)) * np.tile(decay, m)[:, None])[0].T.reshape(q, m, nf)
    channels = [f"Bone{i}:Xrotation" for i in range(m)]
    channels[0] = "LeftUpLeg:Xrotation"
    seqs = []
    for i in range(n_seq):
        p, o = rng.uniform(100, 150), rng.uniform(0, 150)
        t = np.arange(n_frames)
        k = np.floor((t - o) / p).astype(int)
        c = rng.standard_normal((k.max() - k.min() + 1, q)) * (0.2 / (1 + np.arange(q)))
        coef = mean + np.einsum("tq,qmf->tmf", c[k - k.min()], comps)
        z = np.einsum("tmf,tf->tm", coef, fourier.basis((t - o) / p, nf)) + 0.01 * rng.standard_normal((n_frames, m))
        z[rng.random(z.shape) < missing] = np.nan
        seqs.append(MotionSequence(z, channels, 120.0, source=f"synthetic{i}"))
    return seqs


# ---------------------------------------------------------------- sections
def fmt(values):
    v = np.asarray(values, dtype=float)
    return f"{np.median(v):7.2f} (max {np.max(v):6.2f})"


def bench_periods(n_signals):
    print("\n== 1. Period error, frames: median (max) |estimate - truth| ==")
    print(f"{'data':40s} {'stn eq.(1) (ours)':>22s} {'autocorrelation':>22s} {'Lomb-Scargle':>22s}")
    methods = (lambda z, f: estimate_period(z, f).period, autocorrelation_period, lomb_scargle_period)
    for missing, cycles, label in ((0.0, None, ""), (0.2, None, ""), (0.4, None, ""), (0.2, 5000, ", 5000 fr")):
        rng = np.random.default_rng(int(missing * 100) + (cycles or 0))
        errs = [[], [], []]
        n = n_signals if cycles is None else max(3, n_signals // 2)
        for _ in range(n):
            p = rng.uniform(90.0, 170.0)
            z = gait_signal(cycles or int(rng.uniform(3.5, 6.0) * p), p, rng, missing=missing)
            for j, f in enumerate(methods):
                errs[j].append(abs(f(z, 120.0) - p))
        print(f"{f'synthetic, {int(missing * 100)} % missing{label} (n={n})':40s} "
              + " ".join(f"{fmt(e):>22s}" for e in errs))
    for label, files in (("shipped CMU walks", shipped_files()), ("held-out CMU walks", held_out_files())):
        if not files:
            print(f"{label:40s} (not present, skipped)")
            continue
        errs, names = [[], [], []], []
        for path in files:
            seq = read_sequence(path)
            ref = knee_event_period(seq)
            try:
                ours = estimate_period(seq.angles, seq.fps).period
            except CyclicMotionError:
                continue
            names.append(os.path.basename(path)[:-4])
            for j, est in enumerate((ours, autocorrelation_period(seq.angles, seq.fps),
                                     lomb_scargle_period(seq.angles, seq.fps))):
                errs[j].append(abs(est - ref))
        print(f"{f'{label} vs knee events (n={len(names)})':40s} " + " ".join(f"{fmt(e):>22s}" for e in errs))
        within = [int(np.sum(np.array(e) <= 2.0)) for e in errs]
        print(f"{'   within +-2 frames':40s} " + " ".join(f"{f'{w}/{len(names)}':>22s}" for w in within))
        worst = names[int(np.argmax(errs[0]))]
        print(f"{'   ours, per file':40s} " + ", ".join(f"{n} {e:.1f}" for n, e in zip(names, errs[0]))
              + f"  (worst {worst})")


def shipped_files():
    return [os.path.join(REPO, "sample_scenes", "mocap", f"{n}.bvh") for n in SHIPPED]


def held_out_files():
    return [p for p in (os.path.join(HELD_OUT_DIR, f"{n}.bvh") for n in HELD_OUT) if os.path.exists(p)]


def _mask(shape, kind, frac, rng, moving):
    mask = np.zeros(shape, dtype=bool)
    n = shape[0]
    for a in moving:
        if kind == "random":
            mask[:, a] = rng.random(n) < frac
        else:
            length = int(round(frac * n))
            s = int(rng.integers(0, n - length + 1))
            mask[s: s + length, a] = True
    return mask


def bench_imputation(seeds):
    print("\n== 2. Imputation RMSE on masked entries, degrees: median over walks x seeds ==")
    shipped = [read_sequence(p) for p in shipped_files()]
    targets = [(i, s) for i, s in enumerate(shipped)] + [(None, read_sequence(p)) for p in held_out_files()]
    models, train_cycles = {}, {}
    for i in [None] + list(range(len(shipped))):
        train = [s for j, s in enumerate(shipped) if j != i]
        m = CyclicMotionModel().fit(train)
        models[i] = m
        train_cycles[i] = m.fpca_.design.copy()
        train_cycles[i][~m.fpca_.observed] = np.nan
    print(f"(ours: model from the shipped walks other than the target; q = "
          f"{sorted({m.n_components_ for m in models.values()})}; targets: {len(targets)} walks)")
    print(f"{'mask':22s} {'ours (fill)':>12s} {'linear':>12s} {'periodic':>12s} {'hard-impute':>12s}"
          f" {'ours/linear':>12s}")
    for kind in ("random", "contiguous"):
        for frac in (0.1, 0.2, 0.3, 0.4):
            res = [[], [], [], []]
            for seed in range(seeds):
                rng = np.random.default_rng(1000 * seed + int(frac * 100))
                for i, seq in targets:
                    moving = np.flatnonzero(np.ptp(seq.angles, axis=0) > 1e-6)
                    mask = _mask(seq.angles.shape, kind, frac, rng, moving)
                    z = np.where(mask, np.nan, seq.angles)
                    gappy = MotionSequence(z, seq.channels, seq.fps, source=seq.source)
                    model = models[i]
                    proj = model.project(gappy)
                    fills = (model.fill(gappy).angles, linear_fill(z), periodic_fill(z, proj["period"]),
                             hard_impute_fill(z, train_cycles[i], proj["period"], proj["offset"],
                                              model.n_components_))
                    for j, f in enumerate(fills):
                        res[j].append(np.degrees(np.sqrt(np.mean((f[mask] - seq.angles[mask]) ** 2))))
            med = [np.median(r) for r in res]
            ratio = np.median(np.array(res[0]) / np.array(res[1]))
            print(f"{f'{kind} {int(frac * 100)} %':22s} " + " ".join(f"{v:12.2f}" for v in med) + f" {ratio:12.2f}")


def bench_scale(runs):
    print("\n== 3. learn at paper scale: 20 sequences x 5000 frames x 19 angles, 20 % missing ==")
    seqs = paper_scale_sequences(0)
    times, cpu = [], []
    load = os.getloadavg()[0]
    for r in range(runs):
        t0, c0 = time.perf_counter(), time.process_time()
        m = CyclicMotionModel().fit(seqs)
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    tracemalloc.start()
    CyclicMotionModel().fit(seqs)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    data_mb = sum(s.angles.nbytes for s in seqs) / 2**20
    print(f"time: median {np.median(times):.2f} s wall over {runs} runs (min {min(times):.2f}, max {max(times):.2f}); "
          f"CPU median {np.median(cpu):.2f} s; load average before {load:.2f} on {os.cpu_count()} cores")
    print(f"peak memory: {peak / 2**20:.0f} MB traced during fit (input data {data_mb:.0f} MB); "
          f"process max RSS {rss:.0f} MB")
    print(f"model: q = {m.n_components_}, FPCA iterations {m.n_iter_} (converged {m.converged_}), "
          f"alignment iterations {m.alignment_.n_iter} (converged {m.alignment_.converged}), "
          f"cycles {int(m.n_cycles_.sum())}")


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="fewer signals, seeds and runs")
    parser.add_argument("--only", choices=("periods", "imputation", "scale"), help="run one section")
    args = parser.parse_args()
    start = time.perf_counter()
    if args.only in (None, "periods"):
        bench_periods(6 if args.quick else 20)
    if args.only in (None, "imputation"):
        bench_imputation(1 if args.quick else 3)
    if args.only in (None, "scale"):
        bench_scale(3 if args.quick else 5)
    print(f"\n(total {time.perf_counter() - start:.0f} s)")


if __name__ == "__main__":
    main()
