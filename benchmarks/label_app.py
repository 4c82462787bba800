"""How fast the labelling page gets a scene: first open (segment), memory cache, the next
scene after 1.5 s of labelling (segmented in the background), disk cache after a restart.

    .venv/bin/python benchmarks/label_app.py [SCENES_DIR] [--scenes 5] [--repeat 3]

Each JSON line is one case; times are for everything the page fetches for a scene
(meta, region map, segmentation PNG, colour JPEG) over HTTP on localhost, in ms.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import tempfile
import time
import urllib.request
from pathlib import Path

from objcat import runtime  # noqa: E402

runtime.configure()  # numba's threads and layer, before a stage imports numba

from objcat.label import create_app  # noqa: E402
from objcat.label.paths import list_scenes  # noqa: E402
from objcat.label.server import serve_in_background  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
ROUTES = ("scene", "scene/regions", "scene/segmentation.png", "scene/photo.jpg")


def open_scene(url: str, path: str) -> float:
    start = time.perf_counter()
    for route in ROUTES:
        with urllib.request.urlopen(f"{url}/api/{route}?path={path}", timeout=300) as r:
            r.read()
    return (time.perf_counter() - start) * 1000


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("scenes_dir", nargs="?", type=Path,
                        default=Path(os.environ.get("OBJCAT_DATA", ROOT.parent / "shared"
                                                    / "data")) / "mosd" / "learn")
    parser.add_argument("--scenes", type=int, default=5)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    every = list_scenes(args.scenes_dir)
    scenes = every[: args.scenes]
    later = every[args.scenes: 2 * args.scenes + 1]
    with tempfile.TemporaryDirectory() as tmp:
        dataset = Path(tmp) / "ds.json"
        with serve_in_background(create_app(args.scenes_dir, dataset)) as url:
            open_scene(url, scenes[-1])  # compile numba kernels outside the timing
            # backwards, so the prefetch of the next scene never helps: pure first opens
            first = [open_scene(url, s) for s in reversed(scenes[:-1])]
            memory = [open_scene(url, s) for _ in range(args.repeat) for s in scenes]
            prefetched = []
            open_scene(url, later[0])
            for scene in later[1:]:
                time.sleep(1.5)  # the user labels the open scene; the next one segments
                prefetched.append(open_scene(url, scene))
        with serve_in_background(create_app(args.scenes_dir, dataset)) as url:
            disk = [open_scene(url, s) for s in scenes]
    for case, times in (("first_open_segments", first), ("memory_cache", memory),
                        ("next_scene_prefetched", prefetched),
                        ("disk_cache_after_restart", disk)):
        print(json.dumps({"benchmark": "label_app", "case": case, "scenes": len(times),
                          "median_ms": round(statistics.median(times), 1),
                          "max_ms": round(max(times), 1)}))


if __name__ == "__main__":
    main()
