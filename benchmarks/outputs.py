"""Digest of what a fixed set of commands writes: the check that a refactoring changed no
output (theories, dataset files, simulated scenes, experiment datasets, numbers and
reports).

Runs each command in a fresh process with ``--src`` first on the path, so the same script
measures two checkouts (e.g. the base commit unpacked by ``git archive``, and the working
tree). Prints one JSON line per command: the SHA-256 of every file it wrote and of its
``--json`` output itself, with the scratch folder's name and the wall-clock fields
(``seconds``, ``*_ms``...) removed. Compare two
runs with ``--compare A.jsonl B.jsonl`` (exit 1 when they differ).

Usage: python benchmarks/outputs.py --src SRC [--data DIR] [--work DIR] > A.jsonl
       python benchmarks/outputs.py --compare A.jsonl B.jsonl
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MOSD_SCENES = ("learn0.pcd", "learn1.pcd", "learn2.pcd", "learn33.pcd", "learn34.pcd",
               "learn35.pcd")
EXPERIMENTS = ("noise", "nonrelational", "mosd", "recursion")
"""``objcat experiment NAME --size demo``: its dataset folders (simulated arena scenes
with instances and descriptors, the mOSD scenes above, the angle-only set), numbers,
report and plots."""
REPORT_TIME = re.compile(rb"\d+(?:\.\d+)? (?:CPU )?s\b")
TIMING_KEYS = ("seconds", "ms", "frames_per_second", "timings")


def _untimed(value):
    """``value`` without wall-clock fields (they differ run to run)."""
    if isinstance(value, dict):
        return {k: _untimed(v) for k, v in value.items()
                if k not in TIMING_KEYS and not set(k.split("_")) & set(TIMING_KEYS)}
    if isinstance(value, list):
        return [_untimed(v) for v in value]
    return value


def _file_bytes(path: Path, work: Path) -> bytes:
    """A file's bytes with the scratch folder's name (datasets record their scene paths)
    replaced; a JSON file (an experiment's ``results.json``) without its wall-clock
    fields, a report without its times."""
    data = path.read_bytes().replace(str(work).encode(), b"WORK")
    if path.suffix in (".md", ".html"):  # a report's "learned in 1.3 s (0.1 CPU s)"
        return REPORT_TIME.sub(b"T s", data)
    if path.suffix == ".json":
        try:
            return json.dumps(_untimed(json.loads(data)), sort_keys=True).encode()
        except json.JSONDecodeError:
            pass
    return data


def _digest_tree(folder: Path, work: Path) -> dict[str, str]:
    """SHA-256 per file (:func:`_file_bytes`)."""
    return {str(p.relative_to(folder)): hashlib.sha256(_file_bytes(p, work)).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file() and "cache" not in p.parts
            and not p.name.startswith(".")}


def commands(data: Path, work: Path) -> list[tuple[str, list[str], Path | None]]:
    """(name, objcat arguments, folder whose files are digested)."""
    scenes = work / "mosd"
    scenes.mkdir(parents=True, exist_ok=True)
    for name in MOSD_SCENES:
        link = scenes / name
        if not link.exists():
            link.symlink_to(data / "mosd" / "learn" / name)
    trains = ROOT / "tests" / "data" / "trains" / "trains"
    return [
        ("simulate", ["simulate", "arena", "--scenes", "2", "--seed", "5", "--out",
                      str(work / "sim"), "--json"], work / "sim"),
        ("describe", ["describe", str(scenes / "learn0.pcd"), "--json"], None),
        ("dataset build", ["dataset", "build", str(scenes), "--out", str(work / "ds"),
                           "--aleph", "--json"], work / "ds"),
        ("dataset build sim", ["dataset", "build", str(work / "sim"), "--out",
                               str(work / "ds_sim"), "--json"], work / "ds_sim"),
        ("learn trains", ["learn", str(trains), "--out", str(work / "trains.pl"), "--json"],
         None),
        ("learn dataset", ["learn", str(work / "ds"), "--class", "box", "--out",
                           str(work / "rules" / "box.pl"), "--json"], work / "rules"),
        ("learn aleph files", ["learn", str(work / "ds" / "aleph" / "cylindric"), "--out",
                               str(work / "rules_b" / "cylindric.pl"), "--json"],
         work / "rules_b"),
        ("classify", ["classify", str(work / "rules" / "box.pl"), str(work / "ds"), "--json"],
         None),
        ("crossval", ["crossval", str(work / "ds"), "--folds", "2", "--json"], None),
        ("crossval sim", ["crossval", str(work / "ds_sim"), "--folds", "2", "--json"], None),
    ] + [(f"experiment {name}", ["experiment", name, "--size", "demo", "--out",
                                 str(work / f"exp_{name}"), "--mosd", str(scenes), "--json"],
          work / f"exp_{name}") for name in EXPERIMENTS]


def run(src: Path, data: Path, work: Path) -> None:
    env = {**os.environ, "PYTHONPATH": str(src), "OMP_NUM_THREADS": "1"}
    for folder in ("rules", "rules_b"):
        (work / folder).mkdir(parents=True, exist_ok=True)
    for name, argv, folder in commands(data, work):
        done = subprocess.run([sys.executable, "-m", "objcat", *argv], env=env,
                              capture_output=True, text=True)
        record: dict = {"command": name, "exit": done.returncode}
        stdout = done.stdout.replace(str(work), "WORK")  # the scratch folder differs
        try:
            record["stdout"] = _untimed(json.loads(stdout))
        except json.JSONDecodeError:
            record["stdout"] = stdout[-2000:]
            record["stderr"] = done.stderr[-300:]
        if folder is not None and folder.is_dir():
            record["files"] = _digest_tree(folder, work)
        print(json.dumps(record), flush=True)


def compare(a: Path, b: Path) -> int:
    left = [json.loads(line) for line in a.read_text().splitlines() if line.strip()]
    right = [json.loads(line) for line in b.read_text().splitlines() if line.strip()]
    differ = 0
    for x, y in zip(left, right, strict=True):
        same = _untimed(x) == _untimed(y)
        differ += not same
        print(json.dumps({"command": x["command"], "identical": same}))
    return 1 if differ else 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--src", type=Path, default=ROOT / "src")
    parser.add_argument("--data", type=Path, default=ROOT.parent / "shared" / "data")
    parser.add_argument("--work", type=Path, help="scratch folder (default: a new temporary)")
    parser.add_argument("--compare", type=Path, nargs=2, metavar=("A", "B"))
    args = parser.parse_args()
    if args.compare:
        return compare(*args.compare)
    work = args.work or Path(tempfile.mkdtemp(prefix="objcat-outputs-"))
    run(args.src.resolve(), args.data, work)
    return 0


if __name__ == "__main__":
    sys.exit(main())
