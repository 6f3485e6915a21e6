"""The two pictures of the paper's Figure 1, as PNG bytes.

matplotlib is imported inside each function (Agg backend) so that the core
stays importable without it; callers write the bytes with
:func:`~cyclic_motion.core.atomic.atomic_write`.
"""

import io

import numpy as np

from .period import stn_curve


def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def _png(fig, plt):
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    return buf.getvalue()


def stn_png(curves, names, n_angles=6, seed=0):
    """Figure 1 left: signal-to-noise ratio against candidate period.

    Parameters
    ----------
    curves : list of StnCurve
        One per sequence.
    names : list of str
    n_angles : int
        Angles drawn individually for the first sequence (the largest peaks).
    seed : int
        Seed of the white-noise reference series (about 1 at every period).

    Returns
    -------
    bytes
        PNG image.
    """
    plt = _pyplot()
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))
    first = curves[0]
    peaks = np.nanmax(np.where(np.isnan(first.per_channel), -np.inf, first.per_channel), axis=0)
    order = [i for i in np.argsort(peaks)[::-1] if np.isfinite(peaks[i])][:n_angles]
    noise = np.random.default_rng(seed).standard_normal((int(first.periods.max()) * 3, 1))
    white = stn_curve(noise, first.periods.astype(int), min_coverage=0.0)
    ax1.plot(white.periods, white.total, color="0.5", lw=1, label="white noise")
    for i in order:
        ax1.plot(first.periods, first.per_channel[:, i], lw=1, label=first.channels[i])
    ax1.set_yscale("log")
    ax1.set_xlabel("candidate period (frames)")
    ax1.set_ylabel("signal / noise (F)")
    ax1.set_title(f"{names[0]}: single angles")
    ax1.legend(fontsize=7)
    for c, name in zip(curves, names):
        ax2.plot(c.periods, c.total, lw=1.2, label=name)
    ax2.set_yscale("log")
    ax2.set_xlabel("candidate period (frames)")
    ax2.set_ylabel("stn_ratio (sum over angles)")
    ax2.set_title("summed over angles")
    ax2.legend(fontsize=7)
    fig.tight_layout()
    return _png(fig, plt)


def aligned_png(sequences, periods, offsets, channels, names, show=None, reference=None,
                origin="maximum left hip flexion"):
    """Figure 1 right: aligned cycles of several angles across sequences.

    Parameters
    ----------
    sequences : list of ndarray, each shape (T_i, m)
    periods, offsets : array_like, shape (n,)
    channels : sequence of str, length m
    names : list of str
    show : list of str, optional
        Channels to draw (default up to 8 of largest range).
    reference : callable, optional
        ``reference(phase (P,)) -> (P, m)`` drawn in black.
    origin : str
        What phase 0 means, for the axis label.

    Returns
    -------
    bytes
        PNG image.
    """
    plt = _pyplot()
    if show is None:
        ranges = np.nanmax([np.nanmax(s, axis=0) - np.nanmin(s, axis=0) for s in sequences], axis=0)
        show = [channels[i] for i in np.argsort(np.nan_to_num(ranges, nan=-1.0))[::-1][:8]]
    cols = [channels.index(c) for c in show]
    n = len(cols)
    ncol = 4 if n > 4 else n
    nrow = int(np.ceil(n / ncol))
    fig, axes = plt.subplots(nrow, ncol, figsize=(3.0 * ncol, 2.5 * nrow), squeeze=False)
    grid = np.linspace(0.0, 1.0, 200, endpoint=False)
    ref = None if reference is None else reference(grid)
    for ax, j, name in zip(axes.ravel(), cols, show):
        for i, (z, p, o) in enumerate(zip(sequences, periods, offsets)):
            phase = np.mod((np.arange(z.shape[0]) - o) / p, 1.0)
            ax.plot(phase, np.degrees(z[:, j]), ".", ms=1.2, color=f"C{i % 10}",
                    label=names[i] if j == cols[0] else None)
        if ref is not None:
            ax.plot(grid, np.degrees(ref[:, j]), "k-", lw=1)
        ax.set_title(name, fontsize=8)
        ax.set_xlim(0, 1)
        ax.tick_params(labelsize=7)
    for ax in axes.ravel()[n:]:
        ax.axis("off")
    axes[0, 0].legend(fontsize=6, markerscale=5)
    fig.supxlabel(f"phase (0 = {origin})", fontsize=9)
    fig.supylabel("angle (degrees)", fontsize=9)
    fig.tight_layout()
    return _png(fig, plt)
