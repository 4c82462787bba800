"""The paper's angle-only data set (its Metagol experiment), made from simulated scans.

Each simulated arena scene shows one object, whole, as a robot that has driven up to it
sees it (:data:`ANGLE_CAMERA`), and becomes one example: the list of its segmented
planes ordered from the floor up (height of each plane's centroid in the world frame the
simulator records; a robot knows it from its camera pose), with the ``angle/3`` facts
between every two planes of the list and nothing else. A staircase's list then reads
riser, tread, riser, tread, ... (the treads above the camera are not seen), so a
recursive program can walk it step by step. Staircases carry their number of steps (the
generator's draw) so that training and test sets can be split by it.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from objcat.experiments.data import ARENA_BUILD, SimulationSpec, simulate_to
from objcat.io.atomic import atomic_write_text
from objcat.parallel import Executor
from objcat.relational.dataset import AnalysedScene, process_scene
from objcat.relational.examples import Example
from objcat.relational.params import DescriptionParams
from objcat.scenes.record import read_record, sidecar_path

ANGLE_CLASSES = ("staircase", "staircase", "staircase", "step", "box", "wall",
                 "pitch_ramp", "roll_ramp")
"""Floor classes drawn for the set: staircases three times as often (to have each
number of steps 2-7 a few times), the other arena classes as negatives."""


@dataclass(frozen=True)
class AngleExample:
    cls: str
    scene: str
    planes: tuple[str, ...]       # plane ids, lowest centroid first
    steps: int                    # the staircase's number of steps; 0 for other classes


@dataclass
class AngleData:
    examples: list[AngleExample]
    angles: list[tuple[str, str, str]]      # angle(P, Q, Bin) between planes of one example

    def to_json(self) -> dict:
        return {"examples": [e.__dict__ | {"planes": list(e.planes)} for e in self.examples],
                "angles": [list(a) for a in self.angles]}

    @classmethod
    def from_json(cls, data: dict) -> AngleData:
        return cls([AngleExample(e["cls"], e["scene"], tuple(e["planes"]), e["steps"])
                    for e in data["examples"]], [tuple(a) for a in data["angles"]])


ANGLE_BUILD = replace(ARENA_BUILD, description=DescriptionParams())
"""The arena build with the description this experiment was measured with (the sensor
frame's 30-degree angle bins) and the random object ranges (``catalogue="random"``),
which the arena defaults left in issue 19."""


ANGLE_CAMERA = "approach"
"""The scans of the set: one object per scene, seen whole by a robot stopped in front of
it (:attr:`objcat.scenes.generate.SceneConfig.approach`). With the arena's low camera
and several objects per scene (as first measured) half of the staircases showed fewer
than three planes: 3.6-4 m away, hidden behind other objects, or seen from the side
(docs/experiments.md has the count)."""


ANGLE_EXAMPLES = replace(ANGLE_BUILD, step_subsets=False, step_class=None)
"""One example per object: no step runs, no single steps."""


def angle_examples(scene: AnalysedScene, examples: list[Example]
                   ) -> tuple[list[Example], list[tuple[AngleExample, list]]]:
    """The dataset builder's hook (:data:`objcat.relational.dataset.SceneHook`): per
    example its planes from the floor up, its number of steps and its ``angle/3`` pairs."""
    record = read_record(sidecar_path(scene.path))
    pose = np.asarray(record["camera"]["pose"], dtype=float)
    steps = {obj["labels"][0] // 10: int(obj.get("params", {}).get("steps", 0))
             for obj in record["objects"]}
    height = {p.index: float((pose @ np.append(p.centroid, 1.0))[2]) for p in scene.planes}
    ids = {p.index: p.id for p in scene.planes}
    angle_of = {(f.args[0], f.args[1]): f.args[2] for f in scene.facts.get("angle")}
    extras = []
    for example in examples:
        order = sorted(example.planes, key=lambda i: (height[i], i))
        names = tuple(ids[i] for i in order)
        obj = scene.owners[example.planes[0]]
        found = AngleExample(example.cls, scene.key, names,
                             steps.get(obj, 0) if example.cls == "staircase" else 0)
        extras.append((found, [(a, b, str(angle_of[(a, b)])) for a in names for b in names
                               if a != b and (a, b) in angle_of]))
    return examples, extras


def angle_dataset(scenes: int, seed: int, folder: str | Path,
                  executor: Executor | None = None,
                  classes: Sequence[str] = ANGLE_CLASSES) -> AngleData:
    """The angle-only set of ``scenes`` simulated arena scenes (seed ``seed``), cached in
    ``folder`` (``angles.json``; the scenes in ``folder/scenes``)."""
    from objcat.experiments.crossval import running
    folder = Path(folder)
    spec = SimulationSpec(scenes=scenes, seed=seed, floor_classes=tuple(classes),
                          objects=(1, 1), camera=ANGLE_CAMERA, catalogue="random")
    cache = folder / "angles.json"
    if cache.is_file():
        data = json.loads(cache.read_text())
        if data.get("spec") == spec.to_dict():
            return AngleData.from_json(data)
    (folder / "scenes").mkdir(parents=True, exist_ok=True)
    with running(executor) as ex:
        files = ex.map(simulate_to, range(scenes), spec, folder / "scenes", desc="simulate")
        items = [(str(Path(f).resolve()), i, Path(f).stem) for i, f in enumerate(files)]
        results = ex.map(process_scene, items, ANGLE_EXAMPLES, angle_examples,
                         desc="segment")
    examples, angles = [], []
    for result in results:
        for found, pairs in result.extras:
            examples.append(found)
            angles += pairs
    data = AngleData(examples, list(dict.fromkeys(angles)))
    atomic_write_text(cache, json.dumps({"spec": spec.to_dict(), **data.to_json()}) + "\n")
    return data
