"""Datasets for the experiments, made from scenes: simulate -> segment -> describe -> label.

A dataset folder is what ``objcat dataset build`` writes (``examples.json``, ``facts.pl``),
made by the same builder (:func:`objcat.relational.dataset.build_dataset`), plus
``extras.json``: per example the physical object instance it shows (for
leave-one-instance-out splits) and the fixed-length plane-set descriptor of the
non-relational baseline, both of which need the segmentation's planes and so are made in
the same pass, by the builder's hook (:class:`ExperimentExamples`). ``spec.json`` records
how the folder was made; a folder whose spec matches is loaded instead of built again,
and scene files already simulated are kept, so re-runs are fast and an interrupted build
resumes.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from objcat.console import to_json
from objcat.errors import InputError
from objcat.experiments.crossval import running
from objcat.experiments.descriptor import plane_set_descriptor
from objcat.io.atomic import atomic_write_text
from objcat.parallel import Executor
from objcat.relational.dataset import (
    ARENA_OPTIONS,
    ARENA_RENAME,
    AnalysedScene,
    Build,
    BuildOptions,
    build_dataset,
    load_dataset,
    parts_path,
    scene_files,
)
from objcat.relational.examples import Example, ExampleSet
from objcat.relational.facts import FactBase
from objcat.relational.truth import NOT_A_CLASS
from objcat.scenes.generate import (
    ARENA,
    CAMERAS,
    SceneConfig,
    generate_scene,
    render_scene,
    scene_record,
    scene_rng,
)
from objcat.scenes.record import read_record, sidecar_path, write_frame
from objcat.sensors.presets import get_sensor

EXTRAS_FILE = "extras.json"
SPEC_FILE = "spec.json"
ARENA_CLASSES = ("staircase", "step", "wall", "box", "pitch_ramp", "roll_ramp")
FLOOR_CLASSES = ARENA_CLASSES + ("spiral_staircase",)
"""Simulated floor objects: the paper's classes and spiral staircases (robustness)."""
PAPER_CLASSES = ("staircase", "step", "wall", "box", "ramp")
RAMPS = dict(ARENA_RENAME)
"""The paper's five arena classes: its 'pitch/roll ramp' is one class."""
BUILD = BuildOptions(skip_classes=NOT_A_CLASS + ("clutter",))
"""How real scene files (mOSD, at tabletop range) become examples."""
ARENA_BUILD = ARENA_OPTIONS
"""How simulated arena scenes become examples (``objcat dataset build`` picks the same
for arena scenes: :data:`objcat.relational.dataset.ARENA_OPTIONS`)."""


_ORIGINAL = {"camera": "low", "catalogue": "random"}


@dataclass(frozen=True)
class SimulationSpec:
    """Which arena scenes to simulate and how their objects become examples."""

    scenes: int
    seed: int = 0
    floor_classes: tuple[str, ...] = FLOOR_CLASSES
    class_map: Mapping[str, str] = field(default_factory=lambda: dict(RAMPS))
    objects: tuple[int, int] = (2, 4)
    instances: int = 0
    sensor: str = "kinect"
    noise: bool = True
    camera: str = "mast"
    """The camera mount (:data:`objcat.scenes.generate.CAMERAS`): ``mast``, a rescue
    robot's sensor 0.7-1.5 m up pitched 20-60 degrees down at the objects (the default
    since issue 19's decomposition), or ``low`` (0.3-0.8 m, 0-20 degrees, before)."""
    catalogue: str = "nist"
    """The floor objects' generators: ``nist``, the NIST arena's standard elements
    (:mod:`objcat.scenes.nist`, the default since issue 19), or ``random`` (the wide
    ranges of :mod:`objcat.scenes.arena`, before)."""

    def config(self) -> SceneConfig:
        """The scene family these scenes are drawn from."""
        if self.camera not in CAMERAS:
            raise InputError("camera", f"must be one of {', '.join(CAMERAS)}, got "
                             f"{self.camera!r}")
        return replace(ARENA, floor_classes=self.floor_classes, objects=self.objects,
                       instances=self.instances, instance_seed=self.seed,
                       catalogue=self.catalogue, **CAMERAS[self.camera])

    def to_dict(self) -> dict:
        """The spec as JSON data; ``camera`` and ``catalogue`` at their original values
        (``low``, ``random``) are left out, so specs written before they existed still
        name the same cached scenes."""
        data = json.loads(to_json(asdict(self)))
        for key, original in _ORIGINAL.items():
            if data.get(key) == original:
                del data[key]
        return data

    @property
    def name(self) -> str:
        """A folder name that changes whenever anything in the spec does."""
        digest = hashlib.sha1(to_json(self.to_dict()).encode()).hexdigest()[:8]
        return f"arena-{self.scenes}-seed{self.seed}-{digest}"


@dataclass
class Dataset:
    """Examples, their fact base and per-example extras (instance, descriptor)."""

    examples: ExampleSet
    facts: FactBase
    instances: dict[str, str] = field(default_factory=dict)
    descriptors: dict[str, np.ndarray] = field(default_factory=dict)
    folder: Path | None = None

    @property
    def classes(self) -> list[str]:
        return self.examples.classes

    def select(self, classes: Sequence[str] | None = None, sources: Sequence[str] | None = None
               ) -> Dataset:
        """Only the examples of ``classes`` (and ``sources``); None keeps all."""
        keep = [e for e in self.examples.examples
                if (not classes or e.cls in classes) and (not sources or e.source in sources)]
        return replace(self, examples=self.examples.with_examples(keep))

    def groups(self, by: str) -> list[str] | None:
        """Per example the group no split may cut: its scene, its instance, or None."""
        examples = self.examples.examples
        if by == "none":
            return None
        if by == "scene":
            return [e.scene for e in examples]
        if by == "instance":
            return [self.instances.get(e.id, f"{e.scene}/{e.id}") for e in examples]
        raise InputError("--group-by", f"must be none, scene or instance, got {by!r}")


def _instance_names(path: Path) -> dict[int, str]:
    """Object id -> physical instance: the simulator's ``params.instance`` where the
    scene draws from a fixed pool, else the object itself (seen in this scene only)."""
    side = sidecar_path(path)
    if not side.is_file():
        return {}
    names = {}
    for obj in read_record(side)["objects"]:
        instance = obj.get("params", {}).get("instance")
        if instance is not None:
            names[obj["labels"][0] // 10] = str(instance)
    return names


@dataclass(frozen=True)
class ExperimentExamples:
    """The experiments' :data:`objcat.relational.dataset.SceneHook`: examples renamed by
    ``class_map`` and, when ``classes`` is given, only those of ``classes``; per example
    its physical instance and its plane-set descriptor (``extras.json``)."""

    class_map: Mapping[str, str] = field(default_factory=dict)
    classes: tuple[str, ...] = ()

    def __call__(self, scene: AnalysedScene, examples: list[Example]
                 ) -> tuple[list[Example], list[tuple[str, tuple[float, ...]]]]:
        names = _instance_names(scene.path)
        kept, extras = [], []
        for example in examples:
            cls = self.class_map.get(example.cls, example.cls)
            if self.classes and cls not in self.classes:
                continue
            obj = scene.owners[example.planes[0]]
            kept.append(replace(example, cls=cls))
            extras.append((names.get(obj, f"{scene.key}/{obj}"), tuple(plane_set_descriptor(
                [scene.planes[i] for i in example.planes]))))
        return kept, extras


def simulate_to(index: int, spec: SimulationSpec, folder: Path, parts: bool = False) -> Path:
    """Scene ``index`` of the spec's run as PCD + sidecar (kept if already there); with
    ``parts`` also the simulator's per-pixel surface part ids (``.parts.npz``, for oracle
    planes; the scene is rendered again, identically, when only they are missing)."""
    stem = folder / f"scene_{index:04d}"
    pcd = stem.with_suffix(".pcd")
    if pcd.is_file() and stem.with_suffix(".json").is_file() and (
            not parts or parts_path(pcd).is_file()):
        return pcd
    sensor = get_sensor(spec.sensor)
    config = spec.config()
    rng = scene_rng(spec.seed, index)
    scene = generate_scene(config, sensor, rng)
    rendering = render_scene(scene, sensor, int(rng.integers(2**31)), spec.noise)
    record = scene_record(scene, rendering, sensor, index, spec.seed, spec.noise)
    if parts:
        ids = np.where(rendering.object_id >= 0,
                       rendering.object_id * 1000 + rendering.part_id, -1).astype(np.int32)
        tmp = stem.with_name(stem.name + ".parts.tmp.npz")
        np.savez_compressed(tmp, parts=ids)
        os.replace(tmp, parts_path(pcd))
    return write_frame(stem, rendering.cloud.with_(normals=None), record)


def _kept(spec: SimulationSpec) -> tuple[str, ...]:
    return tuple(dict.fromkeys(spec.class_map.get(c, c) for c in spec.floor_classes))


def _build(files: Sequence[Path], folder: Path, options: BuildOptions, hook: ExperimentExamples,
           executor: Executor | None, spec: dict) -> Dataset:
    """The one dataset builder (:func:`objcat.relational.dataset.build_dataset`) with the
    experiments' hook; ``extras.json`` and ``spec.json`` (last: what marks the folder
    complete) written into the folder before it is swapped in."""
    def finish(tmp: Path, build: Build) -> None:
        extras = build.extras
        data = {"instances": {k: inst for k, (inst, _) in extras.items()},
                "descriptors": {k: [round(float(x), 9) for x in desc]
                                for k, (_, desc) in extras.items()}}
        atomic_write_text(tmp / EXTRAS_FILE, json.dumps(data) + "\n")
        atomic_write_text(tmp / SPEC_FILE, to_json(spec, indent=1) + "\n")

    with running(executor) as ex:
        build = build_dataset(files, folder, options, ex, hook=hook, finish=finish,
                              own=(EXTRAS_FILE, SPEC_FILE), relative_paths=False)
    extras = build.extras
    return Dataset(build.dataset, build.facts, {k: inst for k, (inst, _) in extras.items()},
                   {k: np.asarray(desc) for k, (_, desc) in extras.items()}, folder)


def open_dataset(folder: str | os.PathLike[str]) -> Dataset:
    """A dataset folder (ours, or any ``objcat dataset build`` output without extras)."""
    folder = Path(folder)
    examples, facts = load_dataset(folder)
    extras_file = (folder if folder.is_dir() else folder.parent) / EXTRAS_FILE
    instances, descriptors = {}, {}
    if extras_file.is_file():
        try:
            extras = json.loads(extras_file.read_text())
            instances = dict(extras["instances"])
            descriptors = {k: np.asarray(v, dtype=np.float64)
                           for k, v in extras["descriptors"].items()}
        except (json.JSONDecodeError, KeyError, TypeError) as exc:
            raise InputError(extras_file, f"malformed extras file ({exc})") from None
    return Dataset(examples, facts, instances, descriptors, folder)


def _cached(folder: Path, spec: dict) -> Dataset | None:
    try:
        if json.loads((folder / SPEC_FILE).read_text()) == json.loads(to_json(spec)):
            return open_dataset(folder)
    except (FileNotFoundError, json.JSONDecodeError, InputError):
        pass
    return None


def simulated_dataset(spec: SimulationSpec, folder: str | os.PathLike[str],
                      executor: Executor | None = None, options: BuildOptions = ARENA_BUILD,
                      scenes: str | os.PathLike[str] | None = None) -> Dataset:
    """The dataset of ``spec`` in ``folder``, built once; its scenes are simulated into
    ``scenes`` (default ``folder/scenes``) unless already there, so datasets that differ
    only in ``options`` can share them."""
    folder = Path(folder)
    record = {"kind": "simulated", **spec.to_dict(), "build": _options_dict(options)}
    found = _cached(folder, record)
    if found is not None:
        return found
    scenes = Path(scenes) if scenes is not None else folder / "scenes"
    scenes.mkdir(parents=True, exist_ok=True)
    with running(executor) as ex:
        ex.map(simulate_to, range(spec.scenes), spec, scenes, options.planes == "oracle",
               desc="simulate")
        files = [scenes / f"scene_{i:04d}.pcd" for i in range(spec.scenes)]
        return _build(files, folder, options, ExperimentExamples(spec.class_map, _kept(spec)),
                      ex, record)


def scene_dataset(scenes: str | os.PathLike[str] | Sequence[Path], folder: str | os.PathLike[str],
                  classes: Sequence[str] | None = None, executor: Executor | None = None,
                  options: BuildOptions = BUILD) -> Dataset:
    """The dataset of labelled scene files (a folder or a list, e.g. mOSD), built once."""
    files = scene_files(scenes) if isinstance(scenes, str | os.PathLike) else list(scenes)
    folder = Path(folder)
    record = {"kind": "scenes", "scenes": [str(f.resolve()) for f in files],
              "classes": list(classes or []), "build": _options_dict(options)}
    found = _cached(folder, record)
    if found is not None:
        return found
    return _build(files, folder, options, ExperimentExamples(classes=tuple(classes or ())),
                  executor, record)


def _options_dict(options: BuildOptions) -> dict:
    return json.loads(to_json(asdict(options)))
