"""Streaming a long ROS bag through ``objcat segment``: memory stays flat, and frames per
second of reading + segmentation on one core.

Writes (once, or reuses ``--bag``) a ROS 1 bag of ``--frames`` VGA depth frames (16UC1 +
CameraInfo at 10 Hz, the mOSD learn scenes 0-9 in turn, as a Kinect driver records
them), then runs the real command in a child process pinned to one thread
(``OMP_NUM_THREADS=1``, ``NUMBA_NUM_THREADS=1``):

    objcat segment BAG --png-every 0 --json [--end 10]

once over the first 100 frames and once over all of them, and reports for each run the
child's peak RSS (``ru_maxrss``), its CPU time (user + sys, which on a shared machine is
what one core spent, unlike wall time) and frames per CPU second. Flat memory: the peak
RSS of the full run minus that of the 100-frame run; the frames per CPU second after
start-up are the extra frames of the full run over its extra CPU time. Also prints
reading alone (bag to Cloud, in this process) per frame. Goal: >= 50 frames per second of one core.

    .venv/bin/python benchmarks/bag_stream.py [--frames 1000] [--bag PATH]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from objcat import runtime  # noqa: E402

runtime.configure()  # numba's threads and layer, before a stage imports numba
DATA = Path(os.environ.get("OBJCAT_DATA", ROOT.parent / "shared" / "data"))
if not DATA.is_dir():
    DATA = ROOT.parents[1] / "shared" / "data"


def make_bag(path: Path, frames: int) -> None:
    from objcat.camera import fit_intrinsics
    from objcat.io import read_cloud
    from objcat.io.bags import BagWriter

    clouds = []
    for n in range(10):
        cloud = read_cloud(DATA / "mosd" / "learn" / f"learn{n}.pcd")
        clouds.append(cloud.with_(intrinsics=fit_intrinsics(cloud.points), colors=None,
                                  labels=None))
    with BagWriter(path) as bag:
        for k in range(frames):
            bag.write_depth("/camera/depth/image_raw", clouds[k % 10],
                            1_700_000_000 * 10**9 + k * 10**8)


def run_segment(bag: Path, out: Path, end: float | None) -> dict:
    env = {**os.environ, "OMP_NUM_THREADS": "1", "NUMBA_NUM_THREADS": "1",
           "PYTHONPATH": str(ROOT / "src")}
    argv = [sys.executable, "-m", "objcat", "segment", str(bag), "--out", str(out),
            "--png-every", "0", "--json"]
    if end is not None:
        argv += ["--end", str(end)]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    started = time.perf_counter()
    done = subprocess.run(argv, env=env, capture_output=True, text=True, check=True)
    wall = time.perf_counter() - started
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    summary = json.loads(done.stdout)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return {"frames": summary["frames"], "peak_rss_mb": round(after.ru_maxrss / 1024, 1),
            "cpu_s": round(cpu, 2), "wall_s": round(wall, 2),
            "frames_per_cpu_second": round(summary["frames"] / cpu, 1),
            "stream_frames_per_second_wall": summary["frames_per_second"]}


def reading_ms(bag: Path, frames: int = 200) -> float:
    from objcat.io.bags import BagFrames

    for _ in BagFrames(bag, end=0.5):  # one-time imports (rosbags, Numba's cached kernel)
        pass
    started = time.process_time()
    n = 0
    for _ in BagFrames(bag, end=frames / 10):
        n += 1
    return round((time.process_time() - started) * 1000 / n, 2)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=1000)
    parser.add_argument("--bag", type=Path, help="reuse (or create) this bag")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        bag = args.bag or Path(tmp) / "stream.bag"
        if not bag.exists():
            make_bag(bag, args.frames)
        print(json.dumps({"reading_cpu_ms_per_frame": reading_ms(bag)}), flush=True)
        # the ru_maxrss of RUSAGE_CHILDREN is the largest child so far: short run first
        short = run_segment(bag, Path(tmp) / "short", 10.0)
        print(json.dumps({"run": "first 100 frames", **short}), flush=True)
        full = run_segment(bag, Path(tmp) / "full", None)
        print(json.dumps({"run": "all frames", **full}), flush=True)
        print(json.dumps({"summary": "bag_stream", "frames": full["frames"],
                          "rss_growth_mb": round(full["peak_rss_mb"] - short["peak_rss_mb"], 1),
                          "peak_rss_mb": full["peak_rss_mb"],
                          "frames_per_cpu_second": full["frames_per_cpu_second"],
                          # start-up (imports, Numba cache) cancels out of the difference
                          "frames_per_cpu_second_after_startup": round(
                              (full["frames"] - short["frames"])
                              / (full["cpu_s"] - short["cpu_s"]), 1)}))


if __name__ == "__main__":
    main()
