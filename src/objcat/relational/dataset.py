"""Labelled plane-set datasets built automatically from scenes with ground truth.

Per scene: segment the planes, describe them (facts), and give each plane to the object
holding most of its points (a plurality vote over the plane's points; points of no object
do not vote). Each object's plane set is a positive example of the object's class and,
one-vs-rest, a negative of every other class. Support surfaces (mOSD's table, the
simulator's floor and room walls) get facts but, unless ``support_examples``, no example;
objects of unknown class get none either. With ``step_subsets``, an object whose parts are numbered
steps (a staircase) also gives, as in the paper, one extra positive of its class per run
of at least ``min_steps`` consecutive steps shorter than the whole staircase. With
``step_class``, each single step of such an object (its planes, if two or more: a tread
and its riser) is also an example of that class, the concept the paper learns first and
then reuses for staircases.

A dataset is a folder: ``examples.json`` (:mod:`objcat.relational.examples`) and
``facts.pl`` (the background facts of every scene, readable by any Prolog and by
:func:`objcat.relational.facts.read_facts`), and with ``aleph`` the ALEPH files in
``aleph/``. The folder is built whole in a hidden sibling and swapped in
(:func:`objcat.io.atomic.atomic_folder`): an interrupted build leaves the previous
dataset, never a mix of two builds.

This is the one place where scenes become examples: ``objcat dataset build``, the
experiments' datasets (:mod:`objcat.experiments.data`, which add each example's instance
and descriptor through the :data:`SceneHook`, and their own files through ``finish``)
and the angle-only set (:mod:`objcat.experiments.angles`) all run :func:`process_scene`.
"""

from __future__ import annotations

import os
import re
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np

from objcat.errors import InputError
from objcat.geometry.plane import Plane, plane_from_points
from objcat.io.atomic import atomic_folder, atomic_write_text, check_output
from objcat.io.clouds import read_cloud
from objcat.parallel import Executor
from objcat.relational.describe import describe
from objcat.relational.examples import Example, ExampleSet, load_examples, save_examples
from objcat.relational.facts import FactBase, read_facts
from objcat.relational.params import GRIDS, SIZE_GRID, DescriptionParams
from objcat.relational.truth import NOT_A_CLASS, GroundTruth, scene_truth
from objcat.scenes.record import camera_pose, find_record
from objcat.segment.params import KINECT_FAR_PARAMS, KINECT_PARAMS, SegmentationParams

EXAMPLES_FILE = "examples.json"
FACTS_FILE = "facts.pl"
ALEPH_FOLDER = "aleph"
DATASET_ENTRIES = (EXAMPLES_FILE, FACTS_FILE, ALEPH_FOLDER)
"""What a build writes; anything else in an existing dataset folder is carried over."""
PARTS_SUFFIX = ".parts.npz"
PLANE_SOURCES = ("segmented", "oracle")
EXAMPLE_SOURCES = ("ground_truth", "candidates", "both")
"""What a build's examples are: each object's planes (``ground_truth``), the detector's
plane-set candidates labelled from ground truth (``candidates``:
:mod:`objcat.relational.candidate_examples`; rules learned from them are trained as
``objcat detect`` tests them), or both."""


def parts_path(path: str | os.PathLike[str]) -> Path:
    """The simulator's per-pixel surface part file of a scene (``scene.parts.npz``)."""
    path = Path(path)
    return path.with_name(path.stem + PARTS_SUFFIX)


def oracle_planes(cloud, path: str | os.PathLike[str], min_points: int,
                  scene: int | str = 0) -> list[Plane]:
    """One plane per simulated surface part with at least ``min_points`` measured points
    (part ids from the scene's ``.parts.npz``: object id * 1000 + part, -1 for none)."""
    file = parts_path(path)
    try:
        with np.load(file) as data:
            parts = np.asarray(data["parts"]).reshape(-1)
    except (OSError, KeyError, ValueError) as exc:
        raise InputError(file, f"no simulator part ids for oracle planes ({exc})") from None
    points = np.asarray(cloud.points, dtype=np.float64).reshape(-1, 3)
    if len(parts) != len(points):
        raise InputError(file, f"{len(parts)} part ids for {len(points)} points")
    valid = np.isfinite(points).all(axis=1) & (parts >= 0)
    planes = []
    for key in np.unique(parts[valid]):
        indices = np.flatnonzero(valid & (parts == key))
        if len(indices) >= min_points:
            planes.append(plane_from_points(points[indices], indices, len(planes), scene))
    return planes


@dataclass(frozen=True)
class BuildOptions:
    """How scenes become examples (segmentation and description parameters included)."""

    segmentation: SegmentationParams = KINECT_PARAMS
    description: DescriptionParams = field(default_factory=DescriptionParams)
    step_subsets: bool = True
    min_steps: int = 2
    step_class: str | None = None
    support_examples: bool = False
    skip_classes: tuple[str, ...] = NOT_A_CLASS
    rename: tuple[tuple[str, str], ...] = ()
    """(class, new name) pairs applied to every example, e.g. the paper's one 'ramp' class
    for pitch and roll ramps."""
    planes: str = "segmented"
    """``segmented``: the planes the region growing finds; ``oracle``: every surface part
    of the simulator (``<scene>.parts.npz`` beside the scene file) fitted as one plane,
    the perfect segmentation, to measure what the description and learner reach."""
    examples: str = "ground_truth"
    """One of :data:`EXAMPLE_SOURCES`."""
    min_iou: float = 0.5
    """``candidates``: the IoU with an object that makes a candidate its positive."""

    def __post_init__(self) -> None:
        if self.min_steps < 1:
            raise InputError("min_steps", f"must be >= 1, got {self.min_steps}")
        if self.planes not in PLANE_SOURCES:
            raise InputError("planes", f"must be one of {', '.join(PLANE_SOURCES)}, got "
                             f"{self.planes!r}")
        if self.examples not in EXAMPLE_SOURCES:
            raise InputError("examples", f"must be one of {', '.join(EXAMPLE_SOURCES)}, "
                             f"got {self.examples!r}")


@dataclass(frozen=True)
class SceneExamples:
    """What one scene adds to a dataset: its facts and examples, with counts and times
    (not :class:`objcat.scene.pipeline.SceneResult`, a frame's detections), and per
    example what the build's hook added (``extras``; empty without a hook)."""

    key: str
    facts: list
    examples: tuple[Example, ...]
    planes: int
    assigned: int
    segment_ms: float
    describe_ms: float
    extras: tuple = ()


@dataclass(frozen=True)
class AnalysedScene:
    """One scene file segmented, described and labelled: what a :data:`SceneHook` sees."""

    path: Path
    key: str
    planes: list[Plane]
    facts: FactBase
    truth: GroundTruth
    owners: dict[int, int]
    """Plane index -> the object holding most of its points (:func:`plane_owners`)."""


SceneHook = Callable[[AnalysedScene, list[Example]], tuple[list[Example], list]]
"""What a caller adds to the build of each scene (the experiments: each example's
physical instance and plane-set descriptor): given the scene and its ground-truth
examples, the examples to keep and one extra per kept example. It runs in the worker
that analysed the scene, beside the planes, so it must pickle (a module-level function
or a frozen dataclass instance)."""


ARENA_RENAME = (("pitch_ramp", "ramp"), ("roll_ramp", "ramp"))
"""The paper's five arena classes: its 'pitch/roll ramp' is one class."""
ARENA_DESCRIPTION = DescriptionParams(frame="gravity", **GRIDS["22.5"], **SIZE_GRID)
"""The arena datasets' description: the paper's language and its 22.5 degree bin grid,
measured in the gravity-aligned frame (on a robot whose sensor pitches 20-60 degrees the
sensor frame moves every tread and wall across bins), plus ``size/2`` (hull diameter
bins, ours: a step's tread and a crate's top share every bin of the paper's language);
docs/experiments.md, issue 19's decomposition."""
ARENA_OPTIONS = BuildOptions(segmentation=KINECT_FAR_PARAMS, description=ARENA_DESCRIPTION,
                             skip_classes=NOT_A_CLASS + ("clutter",), rename=ARENA_RENAME)
"""How simulated rescue-arena scenes become examples, in ``objcat dataset build`` (which
picks it for scenes whose sidecar says ``"family": "arena"``) and in ``objcat
experiment``: objects stand 0.5-4 m from the Kinect, where the tabletop segmentation
drops most far planes (KINECT_FAR_PARAMS); the gravity frame; clutter gives no example;
ramps are one class."""


def scene_family(files: Sequence[str | os.PathLike[str]]) -> str | None:
    """The simulator's scene family (``arena``, ``home``) of the first file with a
    sidecar, or None (real scans such as mOSD)."""
    for file in files:
        record = find_record(file)
        if record is not None:
            family = record.get("family")
            return str(family) if family is not None else None
    return None


def plane_owners(planes: Sequence[Plane], object_ids: np.ndarray) -> dict[int, int]:
    """Plane index -> id of the object holding most of its points (0 votes for nobody)."""
    owners = {}
    for plane in planes:
        votes = np.bincount(object_ids[plane.indices])
        votes[0] = 0
        if votes.any():
            owners[plane.index] = int(np.argmax(votes))
    return owners


def plane_steps(planes: Sequence[Plane], steps: np.ndarray) -> dict[int, int]:
    """Plane index -> step number most of its points lie on (planes off steps left out)."""
    out = {}
    for plane in planes:
        on = steps[plane.indices]
        on = on[on >= 0]
        if len(on):
            out[plane.index] = int(np.bincount(on).argmax())
    return out


def consecutive_runs(step_planes: dict[int, list[int]], min_steps: int) -> list[list[int]]:
    """Plane sets of every run of >= min_steps consecutive steps, the whole set excluded."""
    numbers = sorted(step_planes)
    runs = []
    for a in range(len(numbers)):
        for b in range(a + min_steps, len(numbers) + 1):
            run = numbers[a:b]
            if run[-1] - run[0] != len(run) - 1:
                break  # a step without planes (occluded) ends the run
            if len(run) < len(numbers):
                runs.append(sorted(p for s in run for p in step_planes[s]))
    return runs


def scene_examples(key: str, planes: Sequence[Plane], truth: GroundTruth,
                   options: BuildOptions) -> list[Example]:
    """The ground-truth examples of one scene (and the step-run extra positives)."""
    owners = plane_owners(planes, truth.object_ids)
    members: dict[int, list[int]] = {}
    for index, obj in owners.items():
        members.setdefault(obj, []).append(index)
    steps = plane_steps(planes, truth.steps) if truth.steps is not None else {}
    examples = []
    rename = dict(options.rename)
    for obj in sorted(members):
        cls = truth.classes.get(obj, "unknown")
        cls = rename.get(cls, cls)
        if cls in options.skip_classes or (obj in truth.support
                                           and not options.support_examples):
            continue
        indices = sorted(members[obj])
        examples.append(Example(cls, key, tuple(indices), "ground_truth"))
        if not options.step_subsets:
            continue
        by_step: dict[int, list[int]] = {}
        for index in indices:
            if index in steps:
                by_step.setdefault(steps[index], []).append(index)
        examples += [Example(cls, key, tuple(run), "subset")
                     for run in consecutive_runs(by_step, options.min_steps)]
        if options.step_class:
            examples += [Example(options.step_class, key, tuple(sorted(step)), "subset")
                         for _, step in sorted(by_step.items())
                         if 2 <= len(step) < len(indices)]
    return examples


def analyse_scene_file(path: str, number: int, options: BuildOptions
                       ) -> tuple[list[Plane], FactBase, GroundTruth, tuple[float, float]]:
    """Read, segment and describe one scene file: its planes, facts and ground truth, with
    the milliseconds spent segmenting and describing."""
    from objcat.segment.region_growing import segment_planes  # numba: loaded to build only

    cloud = read_cloud(path)
    truth = scene_truth(cloud, path)
    start = time.perf_counter()
    if options.planes == "oracle":
        planes = oracle_planes(cloud, path, options.segmentation.min_region_size, number)
    else:
        planes = segment_planes(cloud, options.segmentation, scene=number).planes
    middle = time.perf_counter()
    facts = describe(planes, options.description, cloud.pose)
    end = time.perf_counter()
    return planes, facts, truth, (1000 * (middle - start), 1000 * (end - middle))


def process_scene(item: tuple[str, int, str], options: BuildOptions,
                  hook: SceneHook | None = None) -> SceneExamples:
    """Segment, describe and label one scene file (a task for the executor); ``hook``
    filters the examples and adds an extra per example."""
    path, number, key = item
    planes, facts, truth, (segment_ms, describe_ms) = analyse_scene_file(path, number, options)
    examples = [] if options.examples == "candidates" else \
        scene_examples(key, planes, truth, options)
    if options.examples != "ground_truth":
        given = {e.planes for e in examples}  # "both": a set keeps its ground-truth label
        examples += [e for e in scan_candidate_examples(key, path, planes, truth, options)
                     if e.planes not in given]
    owners = plane_owners(planes, truth.object_ids)
    extras: list = []
    if hook is not None:
        examples, extras = hook(AnalysedScene(Path(path), key, planes, facts, truth, owners),
                                examples)
    return SceneExamples(key, facts.to_json(), tuple(examples), len(planes), len(owners),
                         segment_ms, describe_ms, tuple(extras))


def scan_candidate_examples(key: str, path: str, planes: Sequence[Plane], truth: GroundTruth,
                            options: BuildOptions) -> list[Example]:
    """The detector's candidates of one scan as examples, formed with the pose the
    detector gets (the scene's record) and the description's adjacency gap."""
    from objcat.relational.candidate_examples import candidate_examples  # SciPy: not at start-up

    return candidate_examples(key, planes, truth, camera_pose(path),
                              options.description.adjacency_gap, dict(options.rename),
                              options.skip_classes, options.min_iou)


def write_dataset(out: Path, dataset: ExampleSet, facts: FactBase) -> None:
    """The two files of a dataset folder, each written atomically."""
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / FACTS_FILE, f"% objcat fact base: {len(dataset.scenes)} scenes, "
                      f"{len(facts)} facts.\n" + facts.to_prolog())
    save_examples(dataset, out / EXAMPLES_FILE)


def scene_files(folder: str | os.PathLike[str]) -> list[Path]:
    """The PCD files of a folder in natural order (learn2 before learn10)."""
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError(folder, "not a folder of scenes")
    files = sorted(folder.glob("*.pcd"), key=lambda p: [int(t) if t.isdigit() else t
                                                         for t in re.split(r"(\d+)", p.name)])
    if not files:
        raise InputError(folder, "no .pcd scene files in this folder")
    return files


def _stored_path(file: Path, out_dir: Path | None) -> str:
    file = file.resolve()
    if out_dir is None:
        return str(file)
    try:
        return str(file.relative_to(out_dir.resolve()))
    except ValueError:
        return str(file)


class Build(NamedTuple):
    """What a build wrote: the examples, their fact base and each scene's part."""

    dataset: ExampleSet
    facts: FactBase
    scenes: list[SceneExamples]

    @property
    def extras(self) -> dict[str, object]:
        """Example id -> what the build's hook added for it (of the examples kept)."""
        out: dict[str, object] = {}
        for scene in self.scenes:
            for example, extra in zip(scene.examples, scene.extras, strict=True):
                out.setdefault(example.id, extra)
        return out


Finish = Callable[[Path, Build], None]
"""Writes a caller's own files into the dataset folder being built (before it is
swapped in), e.g. the experiments' ``extras.json`` and ``spec.json``."""


def build_dataset(files: Sequence[str | os.PathLike[str]], out_dir: str | os.PathLike[str],
                  options: BuildOptions | None = None, executor: Executor | None = None,
                  *, aleph: bool = False, hook: SceneHook | None = None,
                  finish: Finish | None = None, own: Sequence[str] = (),
                  relative_paths: bool = True) -> Build:
    """Build and write a dataset folder from scene files; returns what was written. The
    folder appears whole or not at all: ``examples.json``, ``facts.pl``, with ``aleph``
    the ALEPH files in its ``aleph/``, and whatever ``finish`` writes (its entries named
    in ``own``); other entries of an existing folder are carried over. ``hook`` runs on
    every scene (:data:`SceneHook`). Scene files below the folder are stored relative to
    it unless not ``relative_paths``. An example id seen twice keeps its first example.
    """
    options = options or BuildOptions()
    out = check_output(out_dir, folder=True)
    dataset = ExampleSet(segmentation=asdict(options.segmentation),
                         description=options.description.to_dict())
    items = []
    for file in map(Path, files):
        dataset = dataset.add_scene(file.stem, _stored_path(file, out if relative_paths
                                                            else None))
        # absolute, so that workers started in another folder find the file too
        items.append((str(file.resolve()), dataset.scene(file.stem).number, file.stem))
    if len(items) != len({key for _, _, key in items}):
        raise InputError(out, "two scene files share a name; scene keys must be unique")
    executor = executor or Executor()
    facts = FactBase()
    examples: dict[str, Example] = {}
    results = []
    with executor:
        for result in executor.imap(process_scene, items, options, hook, desc="scenes"):
            facts.extend(FactBase.from_json(result.facts))
            for example in result.examples:
                examples.setdefault(example.id, example)
            results.append(result)
    build = Build(dataset.with_examples(examples.values()), facts, results)
    with atomic_folder(out, DATASET_ENTRIES + tuple(own)) as tmp:
        write_dataset(tmp, build.dataset, facts)
        if aleph:
            from objcat.relational.aleph import write_aleph  # aleph imports this module

            write_aleph(build.dataset, facts, tmp / ALEPH_FOLDER)
        if finish is not None:
            finish(tmp, build)
    return build


def load_dataset(folder: str | os.PathLike[str]) -> tuple[ExampleSet, FactBase]:
    """Read a dataset folder written by :func:`build_dataset` (or an examples file)."""
    folder = Path(folder)
    examples_file = folder / EXAMPLES_FILE if folder.is_dir() else folder
    facts_file = examples_file.parent / FACTS_FILE
    if not examples_file.exists():
        raise InputError(folder, f"no {EXAMPLES_FILE}: not a dataset folder")
    if not facts_file.exists():
        raise InputError(facts_file, "no such file (the dataset's fact base)")
    return load_examples(examples_file), read_facts(facts_file)


def summary(dataset: ExampleSet) -> list[dict]:
    """Per class and source: number of examples and planes per example (min/mean/max)."""
    rows = []
    for cls in dataset.classes:
        for source in sorted({e.source for e in dataset.examples if e.cls == cls}):
            sizes = [len(e.planes) for e in dataset.examples
                     if e.cls == cls and e.source == source]
            rows.append({"class": cls, "source": source, "examples": len(sizes),
                         "planes_min": min(sizes), "planes_mean": float(np.mean(sizes)),
                         "planes_max": max(sizes)})
    return rows
