"""A 7000-frame clip tracks to the end without hanging, at reduced N and resolution,
with its time and memory stated (DESIGN's long-input hardening)."""

import subprocess
import sys
import time

import pathlib

import cv2
import numpy as np



ROOT = pathlib.Path(__file__).resolve().parents[2]


def test_7000_frames_track_to_the_end(tmp_path, footage_dir, model_path):
    F, scale = 7000, 4
    truth = dict(np.load(footage_dir / "truth.npz"))
    w, h = (int(v) // scale for v in truth["resolution"])
    cap = cv2.VideoCapture(str(footage_dir / "footage.mp4"))
    frames = []
    while True:
        ok, img = cap.read()
        if not ok:
            break
        frames.append(cv2.resize(img, (w, h), interpolation=cv2.INTER_AREA))
    # The clip played forward and back, over and over: a long, continuous video of the right size.
    loop = frames + frames[-2:0:-1]
    video = tmp_path / "long.mp4"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"mp4v"), 30.0, (w, h))
    for k in range(F):
        writer.write(loop[k % len(loop)])
    writer.release()
    init = dict(truth)
    K = init["K"].copy()
    K[:2] /= scale
    init.update(K=K, resolution=np.array([w, h]), angles=truth["angles"][0], root_position=truth["root_position"][0],
                root_rotation=truth["root_rotation"][0])
    np.savez(tmp_path / "init.npz", **init)
    start = time.perf_counter()
    run = subprocess.run([sys.executable, "-c",
                          "import resource, sys; from cyclic_motion.cli import main; code = main(sys.argv[1:]); "
                          "print('MAXRSS_KB', resource.getrusage(resource.RUSAGE_SELF).ru_maxrss); sys.exit(code)",
                          "track", str(video), "--model", str(model_path), "--init", str(tmp_path / "init.npz"),
                          "--out", str(tmp_path / "r"), "--particles", "64", "--no-overlay", "--quiet"],
                         capture_output=True, text=True, cwd=ROOT, timeout=900)
    seconds = time.perf_counter() - start
    assert run.returncode == 0, run.stderr[-2000:]
    result = np.load(tmp_path / "r" / "result.npz")
    assert result["joints"].shape == (F, 15, 3) and np.isfinite(result["joints"]).all()
    rss_mb = int(run.stdout.split("MAXRSS_KB")[1].split()[0]) / 1024
    print(f"7000 frames at {w}x{h}, N=64: {seconds:.1f} s, peak RSS {rss_mb:.0f} MB")
    assert rss_mb < 2048
