"""Labelled examples: sets of planes of a scene that form an object of a class.

One JSON file per dataset, shared by ``objcat dataset``, ``objcat label`` and
``objcat learn``::

    {"format": "objcat-examples", "version": 1,
     "segmentation": {...parameters that reproduce the plane numbers...},
     "description": {...binning parameters of the fact base (optional)...},
     "scenes": [{"key": "learn0", "number": 0, "file": "learn/learn0.pcd"}, ...],
     "examples": [{"id": "learn0/box/3-4-7", "class": "box", "scene": "learn0",
                   "planes": [3, 4, 7], "source": "ground_truth"}, ...]}

``planes`` are region numbers of the scene's segmentation; the paper-style plane ids
(``pl00_3``) are derived from the scene's ``number``. Scene files are stored relative to
the dataset file when they lie below it, so a dataset folder can be moved as a whole.
Every example is a positive of its class and a negative of every other class
(one-vs-rest); nothing else needs to be stored for negatives.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path

from objcat.errors import InputError
from objcat.geometry.plane import plane_id
from objcat.io.atomic import atomic_write_text
from objcat.io.files import read_json

FORMAT = "objcat-examples"
VERSION = 1
SOURCES = ("ground_truth", "user", "subset", "candidate")
"""candidate: a plane-set candidate of the detector labelled from ground truth
(:mod:`objcat.relational.candidate_examples`)."""


@dataclass(frozen=True)
class Scene:
    key: str
    number: int
    file: str


@dataclass(frozen=True)
class Example:
    cls: str
    scene: str
    planes: tuple[int, ...]
    source: str = "user"

    @property
    def id(self) -> str:
        """Deterministic: the same class, scene and plane set is the same example."""
        return f"{self.scene}/{self.cls}/{'-'.join(map(str, self.planes))}"

    def to_dict(self) -> dict:
        return {"id": self.id, "class": self.cls, "scene": self.scene,
                "planes": list(self.planes), "source": self.source}


@dataclass(frozen=True)
class ExampleSet:
    scenes: tuple[Scene, ...] = ()
    examples: tuple[Example, ...] = ()
    segmentation: dict = field(default_factory=dict)
    description: dict = field(default_factory=dict)

    @property
    def classes(self) -> list[str]:
        return sorted({e.cls for e in self.examples})

    def scene(self, key: str) -> Scene:
        for scene in self.scenes:
            if scene.key == key:
                return scene
        raise InputError("dataset", f"no scene {key!r}")

    def plane_ids(self, example: Example) -> list[str]:
        number = self.scene(example.scene).number
        return [plane_id(number, p) for p in example.planes]

    def with_examples(self, examples) -> ExampleSet:
        return ExampleSet(self.scenes, tuple(examples), self.segmentation, self.description)

    def add_scene(self, key: str, file: str) -> ExampleSet:
        if any(s.key == key for s in self.scenes):
            return self
        number = max((s.number for s in self.scenes), default=-1) + 1
        return ExampleSet(self.scenes + (Scene(key, number, file),), self.examples,
                          self.segmentation, self.description)

    def to_dict(self) -> dict:
        return {"format": FORMAT, "version": VERSION, "segmentation": self.segmentation,
                "description": self.description,
                "scenes": [{"key": s.key, "number": s.number, "file": s.file}
                           for s in self.scenes],
                "examples": [e.to_dict() for e in self.examples]}


def parse_examples(data: object, source: str | os.PathLike[str]) -> ExampleSet:
    """Validate the JSON structure and build an ExampleSet; errors name ``source``."""
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise InputError(source, f"not an objcat examples file (format must be {FORMAT!r})")
    if data.get("version") != VERSION:
        raise InputError(source, f"examples file version {data.get('version')!r} "
                         f"is not {VERSION}")
    try:
        scenes = tuple(Scene(str(s["key"]), int(s["number"]), str(s["file"]))
                       for s in data.get("scenes", []))
        examples = tuple(Example(str(e["class"]), str(e["scene"]),
                                 tuple(int(p) for p in e["planes"]),
                                 str(e.get("source", "user")))
                         for e in data.get("examples", []))
    except (KeyError, TypeError, ValueError) as exc:
        raise InputError(source, f"malformed scene or example entry ({exc!r})") from None
    for name in ("segmentation", "description"):
        if not isinstance(data.get(name, {}), dict):
            raise InputError(source, f"{name!r} must be an object of parameters")
    keys = {s.key for s in scenes}
    for example in examples:
        if example.scene not in keys:
            raise InputError(source, f"example {example.id} names unknown scene "
                             f"{example.scene!r}")
        if example.source not in SOURCES:
            raise InputError(source, f"example {example.id} has unknown source "
                             f"{example.source!r} (one of {SOURCES})")
    return ExampleSet(scenes, examples, dict(data.get("segmentation", {})),
                      dict(data.get("description", {})))


def load_examples(path: str | os.PathLike[str]) -> ExampleSet:
    return parse_examples(read_json(path), path)


def save_examples(examples: ExampleSet, path: str | os.PathLike[str]) -> None:
    """Write atomically: an interrupted save leaves the previous file intact."""
    atomic_write_text(path, json.dumps(examples.to_dict(), indent=1) + "\n")


def scene_path(examples_file: str | os.PathLike[str], scene: Scene) -> Path:
    """Absolute path of a scene file (stored relative to the dataset file's folder)."""
    file = Path(scene.file)
    return file if file.is_absolute() else Path(examples_file).resolve().parent / file
