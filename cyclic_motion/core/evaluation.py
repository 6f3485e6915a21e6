"""A tracking result scored against the footage's truth (the ``evaluate`` command and the API's ``evaluate``)."""

import numpy as np

from . import metrics
from .errors import TrackingError


def evaluate(result, truth):
    """Accuracy of a tracking result.

    Parameters
    ----------
    result : mapping
        ``result.npz`` arrays or a :class:`~cyclic_motion.tracking.result.TrackingResult`
        (``joints`` (F, 15, 3), ``joint_names``, ``angles``, ``channels``,
        optional ``tracked_channels``, ``seconds_per_frame``).
    truth : mapping
        ``truth.npz`` arrays (:func:`~cyclic_motion.core.truth.read_truth`).

    Returns
    -------
    dict
        ``mpjpe_mm``, ``mpjpe_root_relative_mm`` (about the pelvis),
        ``angle_error_deg`` (over the tracked channels the truth has),
        ``reprojection_px``, ``frames``, ``tracking_fps``, and
        ``depth_error_mm`` (mean |pelvis depth error| along the optical axis).

    Raises
    ------
    TrackingError
        More result frames than truth frames, or other evaluation joints.
    """
    F = len(result["joints"])
    if F > len(truth["joints"]):
        raise TrackingError(f"the result has {F} frames, the truth only {len(truth['joints'])}")
    if [str(n) for n in result["joint_names"]] != [str(n) for n in truth["joint_names"]]:
        raise TrackingError("result and truth name different evaluation joints")
    tj = truth["joints"][:F]
    channels = [str(c) for c in result.get("tracked_channels", result["channels"])]
    true_ch = [str(c) for c in truth["channels"]]
    res_ch = [str(c) for c in result["channels"]]
    common = [c for c in channels if c in true_ch and c in res_ch]
    ang = (metrics.angle_error(result["angles"][:, [res_ch.index(c) for c in common]],
                               truth["angles"][:F, [true_ch.index(c) for c in common]]) if common else float("nan"))
    R, t = np.asarray(truth["R"]), np.asarray(truth["t"])

    def depth(J):
        return (J[:, 0] @ R.T + t)[:, 2]

    spf = float(result["seconds_per_frame"])
    return {
        "mpjpe_mm": metrics.mpjpe(result["joints"], tj),
        "mpjpe_root_relative_mm": metrics.mpjpe_root_relative(result["joints"], tj),
        "angle_error_deg": ang,
        "reprojection_px": metrics.reprojection_error(result["joints"], tj, truth["K"], R, t),
        "frames": int(F),
        "tracking_fps": 1.0 / spf if spf > 0 else float("nan"),
        "depth_error_mm": float(np.abs(depth(result["joints"]) - depth(tj)).mean() * 1000.0),
    }
