"""The people matrix of ``bench_track.py --matrix``: bodies × scales × headings × shadows.

Each cell is a clip rendered from a held-out walk (``render``, cached in
``--clips``): a body (the tracker's own cylinders or a clothed, skinned person),
a subject scale S with jittered proportions, a camera heading and cast shadows
on or off. Every clip is tracked through the command line with the usual
initialisation (the nominal skeleton and the frame-0 pose of ``truth.npz``):

* the tracker with its defaults (the run a user makes), and on shadowed clips
  also with ``--no-shadows`` (what the cast-shadow test saves; result files
  made before the test was on by default hold ``--shadows`` rows instead, and
  those were the user's run on shadowed clips);
* the prior-only and no-model baselines;

and scored, absolute and pelvis-relative, against the joints of the person
rendered. Two floors per clip (``core/model_bound.py``): the model floor (the
model fitted to the true angles, on the person's skeleton) and the mismatch
floor (the true motion on the nominal skeleton). The targets of README's table
are checked per non-cylinder clip: absolute ≤ 120 mm and ≤ 0.5× prior-only's,
pelvis-relative closing ≥ 40 % of the gap from prior-only to the higher floor,
the estimated scale within 3 % of the person's.

``--design full`` renders every combination; ``--design half`` crosses shadows
with the heading (shadows on at every other heading) so that each body and
scale is seen at every heading, half of them shadowed, for half the clips.
"""

import itertools
import json
import os
import subprocess
import sys

import numpy as np

BODIES = ("cylinders", "casual", "dress")
SCALES = (0.9, 1.0, 1.1)
#: Headings of the benchmark; the tuning clips use 70, 105 and 135 degrees.
HEADINGS = (30, 120, 210, 300)
#: Proportion jitter of the people (segment lengths within ±5 %).
JITTER = 0.05
#: Camera distance, metres: the walker fills about 40 % of the image height.
DISTANCE = 6.5
#: The shadowed clips' light, from the camera's side (degrees).
LIGHT_AZIMUTH = 60


def cells(bodies, scales, headings, design):
    """The matrix's cells as dicts (body, scale, heading, shadows, index)."""
    out = []
    for i, (body, scale, (h_index, heading)) in enumerate(itertools.product(bodies, scales, enumerate(headings))):
        if design == "full":
            shadow_set = (False, True)
        else:
            shadow_set = ((h_index + i // len(headings)) % 2 == 1,)
        for shadows in shadow_set:
            out.append({"body": body, "scale": scale, "heading": heading, "shadows": shadows})
    for i, cell in enumerate(out):
        cell["index"] = i
    return out


def cell_name(cell, mocap):
    stem = os.path.splitext(os.path.basename(mocap))[0]
    return f"{cell['body']}_S{cell['scale']:.2f}_h{cell['heading']:03d}_{'sh' if cell['shadows'] else 'ns'}_{stem}"


def render_cell(cell, mocap, clips, frames, root):
    """Render the cell's clip unless ``clips`` already holds it; its directory."""
    out = os.path.join(clips, cell_name(cell, mocap))
    if os.path.exists(os.path.join(out, "truth.npz")):
        return out
    os.makedirs(clips, exist_ok=True)
    argv = [sys.executable, "-m", "cyclic_motion", "render", mocap, "--out", out, "--frames", str(frames),
            "--seed", str(100 + cell["index"]), "--azimuth", str(cell["heading"]), "--distance", str(DISTANCE),
            "--body", cell["body"], "--scale", str(cell["scale"]), "--proportion-jitter", str(JITTER),
            "--overwrite"]
    if cell["shadows"]:
        argv += ["--shadows", "--light-azimuth", str(LIGHT_AZIMUTH)]
    proc = subprocess.run(argv, cwd=root, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"render failed ({' '.join(argv[2:])}):\n{proc.stderr[-2000:]}")
    return out


def effective_scale(truth):
    """The one global scale that best maps the nominal skeleton onto the person's (jittered proportions).

    Least squares over the 15 evaluation joints' rest positions about the
    root; it equals ``subject_scale`` without proportion jitter.
    """
    from cyclic_motion.core.joints import evaluation_joints
    from cyclic_motion.core.skeleton import Skeleton

    nominal = Skeleton.from_arrays(truth)
    person = Skeleton.from_arrays(truth, prefix="subject_skeleton_")
    if person is None:
        return float(truth.get("subject_scale", 1.0))
    joints = evaluation_joints(nominal).joints
    a = nominal.rest_positions()[joints] - nominal.rest_positions()[0]
    b = person.rest_positions()[joints] - person.rest_positions()[0]
    return float(np.sum(a * b) / np.sum(a * a))


def floors(footage, model_path):
    """The clip's model floor and mismatch floor (absolute and pelvis-relative, mm)."""
    from cyclic_motion.core.evaluation import evaluate
    from cyclic_motion.core.model import CyclicMotionModel
    from cyclic_motion.core.model_bound import mismatch_bound, model_bound
    from cyclic_motion.core.truth import read_truth

    truth = read_truth(footage)

    def score(joints):
        fake = {"joints": joints, "joint_names": truth["joint_names"], "angles": truth["angles"],
                "channels": truth["channels"], "seconds_per_frame": 0.0}
        row = evaluate(fake, truth)
        return {"abs": row["mpjpe_mm"], "rel": row["mpjpe_root_relative_mm"]}

    model = CyclicMotionModel.load(model_path)
    return {"model": score(model_bound(model, truth, skeleton="subject")[0]),
            "mismatch": score(mismatch_bound(truth))}


def _runs(label, extra, seeds, footage, model, particles, work, track, evaluate):
    rows = []
    for seed in range(seeds):
        out = os.path.join(work, f"{os.path.basename(footage)}_{label}_{seed}")
        track(footage, model, out, particles, seed, extra)
        with np.load(os.path.join(out, "result.npz")) as z:
            scale = float(np.median(z["scale"])) if "scale" in z.files else float("nan")
        row = evaluate(out, footage)
        rows.append({"abs": row["mpjpe_mm"], "rel": row["mpjpe_root_relative_mm"], "scale": scale})
        print(f"  {label} seed {seed}: {rows[-1]['abs']:.1f} / {rows[-1]['rel']:.1f} mm, S {scale:.3f}", flush=True)
    return rows


def run_matrix(args, root, work, track, evaluate, save):
    """Render, track and score every cell; the results dict (also saved to ``args.json`` as they come)."""
    from cyclic_motion.core.truth import read_truth

    data = {"command": " ".join(["benchmarks/bench_track.py", *args.argv]), "particles": args.particles,
            "seeds": args.seeds, "baseline_seeds": args.baseline_seeds, "frames": args.frames, "clips": []}
    if args.json and os.path.exists(args.json):
        with open(args.json) as fh:
            done = {c["name"]: c for c in json.load(fh).get("clips", [])}
    else:
        done = {}
    mocaps = args.mocap.split(",")
    chosen = cells(args.bodies.split(","), [float(s) for s in args.scales.split(",")],
                   [int(h) for h in args.headings.split(",")], args.design)
    for cell in chosen:
        mocap = mocaps[cell["index"] % len(mocaps)]
        name = cell_name(cell, mocap)
        if name in done and done[name].get("complete"):
            data["clips"].append(done[name])
            continue
        print(f"{name}:", flush=True)
        footage = render_cell(cell, mocap, args.clips, args.frames, root)
        truth = read_truth(footage)
        clip = {**cell, "name": name, "mocap": os.path.basename(mocap),
                "true_scale": float(truth.get("subject_scale", 1.0)), "effective_scale": effective_scale(truth),
                "floors": floors(footage, args.model)}
        clip["tracker"] = _runs("tracker", [], args.seeds, footage, args.model, args.particles, work, track, evaluate)
        if cell["shadows"]:
            clip["tracker --no-shadows"] = _runs("no-shadows", ["--no-shadows"], args.baseline_seeds, footage,
                                                 args.model, args.particles, work, track, evaluate)
        for label, flag, seeds in (("prior-only", "prior-only", args.prior_seeds or args.baseline_seeds),
                                   ("no-model", "no-model", args.baseline_seeds)):
            clip[label] = _runs(label, ["--baseline", flag], seeds, footage, args.model,
                                args.particles, work, track, evaluate)
        clip["complete"] = True
        data["clips"].append(clip)
        save(args.json, data)
    return data


def complete_clips(data, clips):
    """Add what older result files lack (the effective scale) from the clips in ``clips``, when there."""
    from cyclic_motion.core.truth import read_truth

    for clip in data["clips"]:
        path = os.path.join(clips or "", clip["name"])
        if "effective_scale" not in clip and clips and os.path.exists(os.path.join(path, "truth.npz")):
            clip["effective_scale"] = effective_scale(read_truth(path))


def _mean(rows, key):
    return float(np.mean([r[key] for r in rows])) if rows else float("nan")


def verdict(clip, label="tracker"):
    """Per-clip figures and target checks (means over seeds) for the tracker row ``label``."""
    rows = clip.get(label) or clip["tracker"]
    ab, rel, scale = _mean(rows, "abs"), _mean(rows, "rel"), _mean(rows, "scale")
    pab, prel = _mean(clip["prior-only"], "abs"), _mean(clip["prior-only"], "rel")
    floor = max(clip["floors"]["model"]["rel"], clip["floors"]["mismatch"]["rel"])
    closed = (prel - rel) / (prel - floor) if prel > floor else float("nan")
    scale_err = scale / clip["true_scale"] - 1.0
    eff = clip.get("effective_scale", clip["true_scale"])
    eff_err = scale / eff - 1.0
    return {"abs": ab, "rel": rel, "scale": scale, "scale_err": scale_err, "prior_abs": pab, "prior_rel": prel,
            "nomodel_abs": _mean(clip["no-model"], "abs"), "nomodel_rel": _mean(clip["no-model"], "rel"),
            "floor_model": clip["floors"]["model"]["rel"], "floor_mismatch": clip["floors"]["mismatch"]["rel"],
            "closed": closed,
            "effective_scale": eff, "eff_err": eff_err,
            "ok_abs": ab <= 120.0 and ab <= 0.5 * pab, "ok_rel": closed >= 0.4, "ok_scale": abs(scale_err) <= 0.03,
            "ok_eff": abs(eff_err) <= 0.03}


def print_matrix(data):
    print(f"\nN = {data['particles']}, {data['seeds']} seeds ({data['baseline_seeds']} for the baselines), "
          f"{data['frames']} frames; mm, means over seeds\n")
    print("| clip | tracker abs / rel | S est / true (effective) | prior-only abs / rel | no-model abs / rel | "
          "floors model / mismatch | gap closed | targets |")
    print("|---|---|---|---|---|---|---|---|")
    tally = {}
    for clip in data["clips"]:
        # The run a user makes: the defaults; in files from before shadows were on by default, --shadows
        # on shadowed footage.
        user = "tracker --shadows" if "tracker --shadows" in clip else "tracker"
        for label in ("tracker", "tracker --shadows", "tracker --no-shadows"):
            if label not in clip:
                continue
            v = verdict(clip, label)
            marks = "".join(("a" if v["ok_abs"] else "-", "r" if v["ok_rel"] else "-", "s" if v["ok_scale"] else "-",
                             "e" if v["ok_eff"] else "-"))
            name = clip["name"] + label[len("tracker"):]
            print(f"| {name} | {v['abs']:.0f} / {v['rel']:.1f} | {v['scale']:.3f} / {clip['true_scale']:.2f} "
                  f"({v['effective_scale']:.3f}) | "
                  f"{v['prior_abs']:.0f} / {v['prior_rel']:.1f} | {v['nomodel_abs']:.0f} / {v['nomodel_rel']:.1f} | "
                  f"{v['floor_model']:.1f} / {v['floor_mismatch']:.1f} | {100 * v['closed']:.0f} % | {marks} |")
            if clip["body"] != "cylinders" and label == user:
                for key in ("ok_abs", "ok_rel", "ok_scale", "ok_eff"):
                    tally.setdefault(key, []).append(v[key])
            elif clip["body"] == "cylinders" and label == "tracker":
                tally.setdefault("cyl_abs", []).append(v["abs"] <= 90.0)
    names = {"ok_abs": "absolute ≤ 120 mm and ≤ 0.5× prior-only", "ok_rel": "pelvis-relative gap closed ≥ 40 %",
             "ok_scale": "scale within 3 % of S", "ok_eff": "scale within 3 % of the effective scale", "cyl_abs": "cylinders absolute ≤ 90 mm"}
    print("\nletters: a absolute, r pelvis-relative, s scale (of S), e scale (of the effective scale) target met")
    for key, oks in tally.items():
        print(f"{names[key]}: {sum(oks)} of {len(oks)} clips")
