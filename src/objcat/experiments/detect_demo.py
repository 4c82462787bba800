"""``objcat demo``'s last part: rules learned from simulated arena scans recognise the
objects of a fresh scan (``objcat detect``), shown in a picture.

A few arena scenes are simulated and labelled from their ground truth (the experiments'
dataset builder), one theory per class is learned with the experiments' settings, and a
scan simulated with another seed is segmented, its plane sets scored and the detections
drawn. Small on purpose (seconds, not minutes): a robot would learn from hundreds of
scans (docs/scene.md has the measured numbers).
"""

from __future__ import annotations

from pathlib import Path

DEMO_CLASSES = ("staircase", "step", "wall", "box")
FRESH_TRIES = 5
"""Fresh scans simulated at most, to find one that shows two objects or more."""
MIN_VISIBLE = 1000
"""Points an object needs in the scan to count as in view."""


def detect_demo(out: str | Path, seed: int = 0, scenes: int = 12) -> tuple[Path, list[tuple]]:
    """Learn, detect and draw; returns the picture's path and one row per detection
    (class, score, planes, rule)."""
    from objcat.console import to_json
    from objcat.experiments.data import SimulationSpec, simulated_dataset
    from objcat.experiments.problems import LEARN_SETTINGS
    from objcat.ilp import induce
    from objcat.io import read_cloud
    from objcat.io.atomic import atomic_write_text
    from objcat.relational.aleph import dataset_problem
    from objcat.scene.classify import RulesClassifier
    from objcat.scene.detect import PlaneSetDetector
    from objcat.scene.detect_render import render_detections
    from objcat.scene.render import save_png
    from objcat.scenes.record import camera_pose

    out = Path(out)
    spec = SimulationSpec(scenes=scenes, seed=seed, floor_classes=DEMO_CLASSES,
                          objects=(3, 4))
    dataset = simulated_dataset(spec, out / spec.name)
    rules = []
    for cls in DEMO_CLASSES:
        if cls not in dataset.classes:
            continue
        theory = induce(dataset_problem(dataset.folder, cls, **LEARN_SETTINGS))
        theory.write(out / f"{cls}.pl")
        rules.append(out / f"{cls}.pl")
    fresh = fresh_scan(SimulationSpec(scenes=FRESH_TRIES, seed=seed + 1000,
                                      floor_classes=DEMO_CLASSES, objects=(3, 4)),
                       out / "fresh")
    detector = PlaneSetDetector(RulesClassifier.from_dataset(rules, dataset.folder))
    cloud = read_cloud(fresh)
    result = detector.detect(cloud, camera_pose(fresh))
    picture = out / "fresh_scan_detections.png"
    save_png(render_detections(cloud, result, detector.classes), picture)
    atomic_write_text(out / "fresh_scan_detections.json", to_json(result.to_dict()) + "\n")
    rows = [(d.cls, round(d.score, 2), " ".join(d.plane_ids), d.rule["clause"])
            for d in result.detections]
    return picture, rows


def fresh_scan(spec, folder: Path) -> Path:
    """The first scan of ``spec`` with at least two objects in view (a mast camera often
    sees a single wall), else its last: the demo should show recognition, not a wall."""
    from objcat.experiments.data import simulate_to
    from objcat.scenes.record import read_record

    for index in range(spec.scenes):
        scan = simulate_to(index, spec, folder)
        record = read_record(scan.with_suffix(".json"))
        if sum(o.get("points", 0) >= MIN_VISIBLE for o in record["objects"]) >= 2:
            break
    return scan
