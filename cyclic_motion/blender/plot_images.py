"""Plots of a learned model as Blender images (drawn with OpenCV: no matplotlib in Blender).

Each image is packed into the .blend and carries its axis mapping as custom
properties (``cm_x_data``/``cm_x_pixel``, ``cm_y_data``/``cm_y_pixel``) so that a
script can read values back off the pixels.
"""

import bpy
import cv2
import numpy as np


W, H = 640, 400
MARGIN = (70, 20, 30, 50)  # left, right, top, bottom
COLORS = [(31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189), (140, 86, 75),
          (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207)]
BLACK = (0, 0, 0)


class Canvas:
    """An RGB plot area with data-to-pixel mapping.

    Parameters
    ----------
    xlim, ylim : (float, float)
        Data ranges of the axes.
    title : str
    """

    def __init__(self, xlim, ylim, title, xlabel="", ylabel=""):
        self.img = np.full((H, W, 3), 255, np.uint8)
        self.xlim = (float(xlim[0]), float(xlim[1]))
        lo, hi = float(ylim[0]), float(ylim[1])
        if hi - lo < 1e-12:
            lo, hi = lo - 1.0, hi + 1.0
        self.ylim = (lo, hi)
        l, r, t, b = MARGIN
        self.px = (l, W - r)
        self.py = (H - b, t)  # pixel rows of ylim[0] and ylim[1]
        cv2.rectangle(self.img, (l, t), (W - r, H - b), BLACK, 1)
        cv2.putText(self.img, title, (l, t - 10), cv2.FONT_HERSHEY_SIMPLEX, 0.5, BLACK, 1, cv2.LINE_AA)
        cv2.putText(self.img, xlabel, (l + (W - l - r) // 2 - 40, H - 12), cv2.FONT_HERSHEY_SIMPLEX, 0.45, BLACK, 1,
                    cv2.LINE_AA)
        cv2.putText(self.img, ylabel, (4, t + 12), cv2.FONT_HERSHEY_SIMPLEX, 0.4, BLACK, 1, cv2.LINE_AA)
        for v in np.linspace(*self.xlim, 5):
            x, y = self.to_px([v], [self.ylim[0]])
            cv2.putText(self.img, f"{v:.4g}", (int(x[0]) - 12, int(y[0]) + 16), cv2.FONT_HERSHEY_SIMPLEX, 0.4, BLACK, 1,
                        cv2.LINE_AA)
        for v in np.linspace(*self.ylim, 5):
            x, y = self.to_px([self.xlim[0]], [v])
            cv2.putText(self.img, f"{v:.3g}", (4, int(y[0]) + 4), cv2.FONT_HERSHEY_SIMPLEX, 0.4, BLACK, 1, cv2.LINE_AA)

    def to_px(self, x, y):
        """Pixel columns and rows (top-down) of data points, shape (n,) each."""
        x, y = np.asarray(x, float), np.asarray(y, float)
        u = self.px[0] + (x - self.xlim[0]) / (self.xlim[1] - self.xlim[0]) * (self.px[1] - self.px[0])
        v = self.py[0] + (y - self.ylim[0]) / (self.ylim[1] - self.ylim[0]) * (self.py[1] - self.py[0])
        return u, v

    def line(self, x, y, color, thickness=1):
        """Polyline through the finite points (breaks at NaN)."""
        u, v = self.to_px(x, y)
        ok = np.isfinite(u) & np.isfinite(v)
        runs = np.split(np.arange(len(u)), np.nonzero(~ok)[0])
        for run in runs:
            run = run[ok[run]]
            if len(run) > 1:
                pts = np.round(np.column_stack([u[run], v[run]]) * 16).astype(np.int32)
                cv2.polylines(self.img, [pts], False, color, thickness, cv2.LINE_AA, shift=4)

    def points(self, x, y, color, radius=3):
        u, v = self.to_px(x, y)
        for a, b in zip(u, v):
            if np.isfinite(a) and np.isfinite(b):
                cv2.circle(self.img, (int(round(a)), int(round(b))), radius, color, -1, cv2.LINE_AA)

    def vline(self, x, color, thickness=1):
        u, _ = self.to_px([x], [self.ylim[0]])
        cv2.line(self.img, (int(round(u[0])), self.py[1]), (int(round(u[0])), self.py[0]), color, thickness)

    def legend(self, labels, colors):
        for i, (lab, col) in enumerate(zip(labels, colors)):
            y = MARGIN[2] + 14 + 14 * i
            cv2.line(self.img, (W - MARGIN[1] - 150, y - 4), (W - MARGIN[1] - 130, y - 4), col, 2)
            cv2.putText(self.img, lab[:22], (W - MARGIN[1] - 125, y), cv2.FONT_HERSHEY_SIMPLEX, 0.38, BLACK, 1,
                        cv2.LINE_AA)

    def to_image(self, name):
        """A packed Blender image of the canvas (replacing an image of that name)."""
        old = bpy.data.images.get(name)
        if old is not None:
            bpy.data.images.remove(old)
        image = bpy.data.images.new(name, W, H, alpha=False)
        rgba = np.concatenate([self.img[::-1].astype(np.float32) / 255.0, np.ones((H, W, 1), np.float32)], axis=2)
        image.pixels.foreach_set(rgba.ravel())
        image.pack()
        image["cm_x_data"] = list(self.xlim)
        image["cm_x_pixel"] = [float(p) for p in self.px]
        image["cm_y_data"] = list(self.ylim)
        image["cm_y_pixel"] = [float(H - 1 - p) for p in self.py]  # Blender rows count from the bottom
        return image


def snr_image(model, name="CM SNR"):
    """Summed signal-to-noise ratio over candidate periods, one curve per training sequence,
    with each detected period marked (the paper's Figure 1, left)."""
    curves = model.stn_curves_ or []
    if not curves:
        return None
    xs = np.concatenate([c.periods for c in curves])
    ys = np.concatenate([c.total for c in curves])
    c = Canvas((xs.min(), xs.max()), (0, np.nanmax(ys) * 1.05), "signal-to-noise ratio vs period",
               "candidate period (frames)", "stn")
    for i, (curve, p) in enumerate(zip(curves, model.periods_)):
        col = COLORS[i % len(COLORS)]
        c.line(curve.periods, np.where(curve.admissible, curve.total, np.nan), col, 2)
        c.vline(p, col)
    c.legend([f"{s}: {p:.1f}" for s, p in zip(model.sources_, model.periods_)],
             [COLORS[i % len(COLORS)] for i in range(len(curves))])
    return c.to_image(name)


def aligned_image(model, sequences, channels=None, name="CM Aligned Cycles"):
    """Several angles of every training sequence folded onto the aligned phase (Figure 1, right)."""
    channels = channels or [ch for ch in ("LeftUpLeg:Xrotation", "LeftLeg:Xrotation", "RightUpLeg:Xrotation",
                                          "LeftArm:Zrotation") if ch in model.channels_] or list(model.channels_[:4])
    vals = []
    for s in sequences:
        vals.append(np.rad2deg(s.select(channels).angles))
    allv = np.concatenate(vals)
    c = Canvas((0, 1), (np.nanmin(allv), np.nanmax(allv)), "aligned cycles", "phase", "degrees")
    for s, v, p, o in zip(sequences, vals, model.periods_, model.offsets_):
        phase = np.mod((np.arange(s.n_frames) - o) / p, 1.0)  # the model's phase convention
        order = np.argsort(phase)
        for k in range(len(channels)):
            c.points(phase[order][::3], v[order, k][::3], COLORS[k % len(COLORS)], 1)
    c.legend(channels, COLORS[: len(channels)])
    return c.to_image(name)


def eigencurve_image(model, channel="LeftUpLeg:Xrotation", k=2.0, name="CM Eigen-curves"):
    """The mean cycle of one angle and mean +- k sigma along each of the first components."""
    if channel not in model.channels_:
        channel = model.channels_[0]
    j = model.channels_.index(channel)
    phase = np.linspace(0, 1, 200)
    mean = np.rad2deg(model.evaluate(phase)[:, j])
    curves = []
    for q in range(min(model.n_components_, 4)):
        c = np.zeros(model.n_components_)
        c[q] = k * model.sigma_[q]
        curves.append((np.rad2deg(model.evaluate(phase, c)[:, j]), np.rad2deg(model.evaluate(phase, -c)[:, j])))
    allv = np.concatenate([mean] + [a for pair in curves for a in pair])
    cv = Canvas((0, 1), (allv.min(), allv.max()), f"{channel}: mean +- {k:g} sigma per component", "phase", "degrees")
    for q, (plus, minus) in enumerate(curves):
        col = COLORS[q % len(COLORS)]
        cv.line(phase, plus, col, 1)
        cv.line(phase, minus, col, 1)
    cv.line(phase, mean, BLACK, 2)
    cv.legend(["mean"] + [f"component {q + 1}" for q in range(len(curves))], [BLACK] + COLORS[: len(curves)])
    return cv.to_image(name)


def scores_image(model, name="CM Cycle Scores"):
    """Scatter of every training cycle's scores on components 1 and 2 (in sigma units)."""
    res = getattr(model, "fpca_", None)
    if res is None or model.n_components_ < 2:
        return None
    z = res.scores[:, :2] / model.sigma_[:2]
    lim = max(3.0, float(np.abs(z).max()) * 1.1)
    c = Canvas((-lim, lim), (-lim, lim), "cycle scores (sigma units)", "component 1", "component 2")
    counts = np.cumsum([0] + list(model.n_cycles_))
    for i in range(len(model.n_cycles_)):
        rows = slice(counts[i], counts[i + 1])
        c.points(z[rows, 0], z[rows, 1], COLORS[i % len(COLORS)], 4)
    c.legend(list(model.sources_), COLORS[: len(model.sources_)])
    return c.to_image(name)
