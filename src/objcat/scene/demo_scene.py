"""The demo's scene step: a simulated home frame, a model database built from procedural
models of every class the home scenes hold, calibrated on its held-out views, its scene
stacker fitted on a few simulated home scenes of another seed, and the scene pipeline's
annotated picture of what stands on the floor and tables. A candidate
whose calibrated score is below ``min_score`` is shown as ``unknown`` rather than named
with a confidence it does not have.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from objcat.console import print_table, to_json
from objcat.io.atomic import atomic_write_text
from objcat.scene.classify import DatabaseClassifier
from objcat.scene.pipeline import ScenePipeline
from objcat.scene.render import render_scene, save_png
from objcat.segment.support import RobotGeometry

#: the twelve classes of the home scenes' furniture and tabletop objects
DEMO_CLASSES = ("armchair", "ball", "bottle", "bowl", "can", "cereal_box", "cup",
                "dining_chair", "mug", "office_chair", "plate", "table")
#: the robot distance the demo's models are seen from (objcat models build --ranges)
DEMO_RANGES = (1.8,)
#: simulated home scenes (another seed than the demo's frame) the scene stacker is
#: fitted on (objcat models calibrate --scenes)
STACKER_SCENES = 16


def scene_demo(out: Path, seed: int = 0, per_class: int = 3, scene: int = 1,
               min_score: float = 0.5) -> Path:
    """Run the pipeline on simulated home scene ``scene``; returns the picture's path."""
    from objcat.scenes.generate import simulate_scene
    from objcat.sensors.presets import get_sensor
    from objcat.shape.classes import load_class_table
    from objcat.shape.database import BuildConfig, build
    from objcat.shape.sources import procedural_models

    out.mkdir(parents=True, exist_ok=True)
    db = out / "demo_models.db"
    from objcat.experiments.naming import fit_scene_stacker
    from objcat.shape.calibration import fit_database
    from objcat.shape.views import ViewParams

    views = ViewParams(elevations=(), ranges=DEMO_RANGES)  # as candidates look
    for _ in build(db, procedural_models(DEMO_CLASSES, per_class, seed=seed),
                   load_class_table(), BuildConfig(seed=seed, views=views)):
        pass
    fit_database(db)  # needs >= 2 models per class: each is held out in turn
    fit_scene_stacker(db, [training_scenes(out / "training_scenes", seed + 1)])
    rendering, record = simulate_scene("home", get_sensor("kinect"), seed, scene)
    robot = RobotGeometry.from_pose(np.asarray(record["camera"]["pose"]))
    pipeline = ScenePipeline(classifiers=[DatabaseClassifier(db)], min_score=min_score)
    result = pipeline.run(rendering.cloud, robot, scene="demo")
    picture = out / "scene_detections.png"
    save_png(render_scene(rendering.cloud, result), picture)
    atomic_write_text(out / "scene_detections.json", to_json(result.to_dict()) + "\n")
    truth = ", ".join(o["class"] for o in record["objects"] if o["points"] > 0)
    print(f"simulated home scene {scene} holds: {truth}")
    print_table([(d.label, round(d.score, 2), len(d.candidate.indices),
                  " x ".join(f"{s:.2f}" for s in d.candidate.box.size), d.candidate.support)
                 for d in result.detections], ["class", "score", "points", "size (m)",
                                               "support"])
    print(f"{len(result.supports)} support planes (floor and table tops), "
          f"{result.timings_ms['total']:.0f} ms")
    return picture


def training_scenes(folder: Path, seed: int, scenes: int = STACKER_SCENES) -> Path:
    """``scenes`` labelled home frames of ``seed`` in ``folder`` (as ``objcat simulate
    home`` writes them), for the scene stacker."""
    from objcat.scenes.generate import simulate_scene
    from objcat.scenes.record import write_frame
    from objcat.sensors.presets import get_sensor

    folder.mkdir(parents=True, exist_ok=True)
    for index in range(scenes):
        stem = folder / f"scene_{index:04d}"
        if not stem.with_suffix(".pcd").is_file():
            rendering, record = simulate_scene("home", get_sensor("kinect"), seed, index)
            write_frame(stem, rendering.cloud, record)
    return folder
