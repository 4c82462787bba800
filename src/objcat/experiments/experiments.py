"""The PLOCRL paper's experiments, each from scenes to a report (``objcat experiment NAME``).

Every experiment starts from scenes: simulated rescue-arena frames (``objcat.scenes``,
through the Kinect model) or the real mOSD Kinect frames, segmented into planes,
described as facts and labelled from ground truth (:mod:`objcat.experiments.data`); only
then does the learner run. Datasets are cached under ``CACHE`` (default ``OUT/datasets``)
by what made them, so re-running an experiment, or another experiment on the same
scenes, skips straight to learning. ``size`` picks the scale: ``full`` is the paper's
(about 900 arena examples, 10 folds), ``small`` a few scenes for tests and demos.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from objcat.console import to_json
from objcat.errors import InputError
from objcat.experiments.crossval import (
    Counts,
    CrossValidation,
    compare_multiclass,
    crossvalidate,
    learn_and_test,
    learn_theories,
    running,
    splits,
    summarise,
)
from objcat.experiments.data import (
    ARENA_BUILD,
    ARENA_CLASSES,
    PAPER_CLASSES,
    Dataset,
    SimulationSpec,
    scene_dataset,
    scene_files,
    simulated_dataset,
)
from objcat.experiments.problems import ABLATIONS, Problems, make_problems, plane_sets
from objcat.experiments.report import Report, plot_coverage, plot_metric, pm
from objcat.ilp import Theory
from objcat.io.atomic import atomic_write_text
from objcat.parallel import Executor
from objcat.relational.dataset import BuildOptions
from objcat.relational.params import GRIDS, SIZE_GRID, DescriptionParams

PAPER = {"no noise": (97.61, 96.09, 91.36), "noise 10": (97.25, 91.12, 94.09)}
"""Mean accuracy, precision, recall of the paper's Tables 1 and 2 (real arena data)."""


def default_mosd() -> Path:
    """``$OBJCAT_DATA/mosd/learn``, else ``shared/data/mosd/learn`` beside a folder above
    this package or the working directory (as the tests find it)."""
    if os.environ.get("OBJCAT_DATA"):
        return Path(os.environ["OBJCAT_DATA"]) / "mosd" / "learn"
    for start in (Path(__file__).resolve(), Path.cwd().resolve()):
        for folder in start.parents:
            if (folder / "shared" / "data" / "mosd" / "learn").is_dir():
                return folder / "shared" / "data" / "mosd" / "learn"
    return Path("shared/data/mosd/learn")


@dataclass(frozen=True)
class Size:
    scenes: int
    folds: int
    noise: int
    instance_scenes: int
    instances: int
    mosd_scenes: tuple[int, ...] | None  # None: all of the folder
    mosd_folds: int
    objects: tuple[int, int] = (2, 4)
    floor_classes: tuple[str, ...] | None = None
    angle_scenes: int = 200
    """Scenes of the recursion experiment's angle-only data set (one object each)."""


SIZES = {
    "small": Size(scenes=12, folds=3, noise=2, instance_scenes=10, instances=2,
                  mosd_scenes=(0, 1, 2, 3, 33, 34, 35, 36), mosd_folds=2,
                  objects=(3, 4), angle_scenes=36),
    "medium": Size(scenes=120, folds=5, noise=10, instance_scenes=120, instances=5,
                   mosd_scenes=None, mosd_folds=10),
    "full": Size(scenes=440, folds=10, noise=10, instance_scenes=120, instances=5,
                 mosd_scenes=None, mosd_folds=10),
    "demo": Size(scenes=10, folds=2, noise=2, instance_scenes=8, instances=2,
                 mosd_scenes=(0, 1, 33, 34), mosd_folds=2, objects=(3, 4),
                 floor_classes=("staircase", "staircase", "step", "wall", "box"),
                 angle_scenes=24),
}


@dataclass
class Context:
    out: Path
    size: Size
    seed: int = 0
    executor: Executor = field(default_factory=Executor)
    cache: Path | None = None
    mosd: Path = field(default_factory=default_mosd)

    @property
    def datasets(self) -> Path:
        return self.cache or self.out / "datasets"

    def arena(self, options: BuildOptions = ARENA_BUILD, **changes) -> Dataset:
        """The arena dataset of this size (``changes`` to its SimulationSpec); other build
        ``options`` get their own folder but share the simulated scenes."""
        spec = SimulationSpec(scenes=self.size.scenes, seed=self.seed,
                              objects=self.size.objects)
        if self.size.floor_classes:
            spec = replace(spec, floor_classes=self.size.floor_classes)
        spec = replace(spec, **changes)
        folder = self.datasets / spec.name
        if options != ARENA_BUILD:
            digest = hashlib.sha1(to_json(asdict(options)).encode()).hexdigest()[:8]
            return simulated_dataset(spec, folder.with_name(f"{spec.name}-{digest}"),
                                     self.executor, options, folder / "scenes")
        return simulated_dataset(spec, folder, self.executor)

    def crossval(self, problems: Problems, classes: Sequence[str], groups) -> CrossValidation:
        return crossvalidate(problems, classes, self.size.folds, self.seed, groups,
                             self.executor)


@dataclass
class Outcome:
    report: Report
    results: dict


def _labels(ds: Dataset, rename: dict[str, str] | None = None) -> list[str]:
    rename = rename or {}
    return [rename.get(e.cls, e.cls) for e in ds.examples.examples]


def _positives(labels: Sequence[str]) -> dict[str, int]:
    return {c: labels.count(c) for c in dict.fromkeys(labels)}


def _evaluable(ds: Dataset, labels: Sequence[str], folds: int,
               wanted: Sequence[str] = PAPER_CLASSES) -> list[str]:
    """The wanted classes with enough examples (and scenes) on both sides of every fold."""
    scenes = ds.groups("scene")
    out = []
    for cls in wanted:
        pos = {g for g, lab in zip(scenes, labels, strict=True) if lab == cls}
        neg = {g for g, lab in zip(scenes, labels, strict=True) if lab != cls}
        if min(len(pos), len(neg)) >= folds:
            out.append(cls)
    return out


def _dataset_text(ds: Dataset, labels: Sequence[str]) -> str:
    counts = ", ".join(f"{c} {n}" for c, n in sorted(_positives(list(labels)).items()))
    return (f"{len(labels)} examples from {len(ds.examples.scenes)} scenes ({counts}); "
            f"{len(ds.facts)} facts. Folds group examples by scene, so no scene lends "
            "planes to both training and test data.")


def _cv_tables(report: Report, cvs: dict[str, CrossValidation]) -> None:
    rows = []
    for name, cv in cvs.items():
        for cls, s in cv.classes.items():
            rows.append([name, cls, pm(s.accuracy, s.accuracy_std),
                         pm(s.precision, s.precision_std), pm(s.recall, s.recall_std)])
        mean = cv.mean
        rows.append([name, "**mean**", *(100 * mean[k] for k in
                                         ("accuracy", "precision", "recall"))])
    report.table(rows, ["setting", "class", "accuracy (%)", "precision (%)", "recall (%)"])


def _rule_tables(report: Report, cvs: dict[str, CrossValidation]) -> None:
    rows = [[name, cls, s.rules, s.compression] for name, cv in cvs.items()
            for cls, s in cv.classes.items()]
    report.table(rows, ["setting", "class", "general rules per theory (mean over folds)",
                        "mean compression P - N - L + 1"])


def _theories(report: Report, theories: dict[str, Theory], title: str) -> None:
    report.heading(title)
    for cls, theory in theories.items():
        general = theory.general_rules
        report.text(f"{cls}: {len(general)} general rules and {len(theory.rules) - len(general)} "
                    "single examples kept as facts (as ALEPH keeps an example no clause "
                    "generalises)")
        report.rules(Theory(theory.target, general))


def _accuracy_plot(ctx: Context, cvs: dict[str, CrossValidation], name: str,
                   report: Report) -> None:
    plot_metric({k: {c: (s.accuracy, s.accuracy_std) for c, s in cv.classes.items()}
                 for k, cv in cvs.items()}, ctx.out / name)
    report.image(name, "accuracy per class (mean over folds, error bars one standard "
                       "deviation)")


def _coverage_plot(ctx: Context, theories: dict[str, Theory], labels: Sequence[str],
                   name: str, report: Report) -> None:
    plot_coverage(theories, _positives(list(labels)), ctx.out / name)
    report.image(name, "rule coverage: share of each class's positives covered by each "
                       "learned rule")


# ---- the experiments -------------------------------------------------------------------

def noise(ctx: Context) -> Outcome:
    """Tables 1-4: no noise allowed vs noise N (negatives a clause may cover)."""
    ds = ctx.arena().select(PAPER_CLASSES)
    labels, sets = _labels(ds), plane_sets(ds)
    report = Report("Noise: cross-validation with and without noise (paper Tables 1-4)")
    report.text(_dataset_text(ds, labels))
    classes = _evaluable(ds, labels, ctx.size.folds)
    cvs, theories = {}, {}
    for name, level in (("no noise", 0), (f"noise {ctx.size.noise}", ctx.size.noise)):
        problems = make_problems(ds.facts, sets, labels, {"noise": level})
        cvs[name] = ctx.crossval(problems, classes, ds.groups("scene"))
        theories[name] = learn_theories(problems, [c for c in PAPER_CLASSES if c in labels],
                                        ctx.executor)
    report.heading(f"Accuracy, precision and recall ({ctx.size.folds}-fold, Tables 1-2)")
    _cv_tables(report, cvs)
    report.table([[k, *v] for k, v in PAPER.items()],
                  ["paper (real arena)", "mean accuracy", "mean precision", "mean recall"])
    _accuracy_plot(ctx, cvs, "noise_accuracy.png", report)
    report.heading("Rules and compression (Tables 3-4)")
    _rule_tables(report, cvs)
    for name, th in theories.items():
        _theories(report, th, f"Rules learned from all examples, {name}")
    _coverage_plot(ctx, theories["no noise"], labels, "noise_coverage.png", report)
    return Outcome(report, {"examples": len(labels),
                            **{k: cv.to_dict() for k, cv in cvs.items()},
                            "rules": {k: {c: [r.clause for r in t.general_rules]
                                          for c, t in th.items()}
                                      for k, th in theories.items()}})


MAX_SUBSET_PLANES = 8
"""subset/2 enumerates 2^n sub-sets: examples with more planes stay out of ``background``."""

BACKGROUND_MINACC = 0.65
"""(ours) Every staircase search in ``background`` accepts any clause at least this
precise on its training examples (ALEPH's ``minacc``; noise unbounded). Two intersecting
steps also occur in ramps and single steps, so with the other experiments' noise 0 (or the
paper's 10) no clause of the concept language is acceptable on our arena data."""


def background(ctx: Context) -> Outcome:
    """Concept reuse: learn ``step`` (step objects and the single steps of staircases),
    then ``staircase`` from ``step``: ``step_in(S, A)``, a sub-set S of A that is a step
    (the paper's ``subset(S, A), step(S)``, ``problems.part_rule``), and ``intersect/2``."""
    ds = ctx.arena(replace(ARENA_BUILD, step_class="step")).select(PAPER_CLASSES)
    keep = [e for e in ds.examples.examples if len(e.planes) <= MAX_SUBSET_PLANES]
    ds = replace(ds, examples=ds.examples.with_examples(keep))
    labels, sets = _labels(ds), plane_sets(ds)
    plain = make_problems(ds.facts, sets, labels)
    step = learn_theories(plain, ["step"], ctx.executor)["step"]
    n_step = labels.count("step")
    strong = Theory(step.target, tuple(r for r in step.general_rules
                                       if (r.pos or 0) >= 0.1 * n_step))
    report = Report("Background knowledge: staircase from step (paper Section 6.3)")
    report.text(_dataset_text(ds, labels) + " Step examples are the step objects and each "
                "single step (tread and riser) of a staircase. Examples with more than "
                f"{MAX_SUBSET_PLANES} planes are left out (subset/2 enumerates every "
                f"sub-set). Staircase rules need a training precision of {BACKGROUND_MINACC} "
                "(ALEPH's minacc, noise unbounded); `step_in(S, A)` is `subset(S, A), step(S)`.")
    _theories(report, {"step": step}, "Step rules learned from all examples")
    settings = {"staircase from planes only": ((), True),
                "staircase from all step rules": ((step,), False),
                "staircase from step rules covering >= 10% of steps": ((strong,), False)}
    cvs, theories = {}, {}
    for name, (bg, planes) in settings.items():
        if bg and not bg[0].general_rules:
            report.text(f"{name}: no step rule qualifies, so this setting is left out.")
            continue
        problems = make_problems(ds.facts, sets, labels,
                                 {"noise": len(labels), "minacc": BACKGROUND_MINACC},
                                 background=bg, planes=planes)
        cvs[name] = ctx.crossval(problems, ["staircase"], ds.groups("scene"))
        theories[name] = learn_theories(problems, ["staircase"], ctx.executor)["staircase"]
    report.heading(f"Staircase, {ctx.size.folds}-fold cross-validation")
    _cv_tables(report, cvs)
    _rule_tables(report, cvs)
    for name, theory in theories.items():
        _theories(report, {"staircase": theory}, f"Rules: {name}")
    _accuracy_plot(ctx, cvs, "background_accuracy.png", report)
    return Outcome(report, {"step_rules": len(step.general_rules),
                            "strong_step_rules": len(strong.rules),
                            **{k: cv.to_dict() for k, cv in cvs.items()},
                            "rules": {k: [r.clause for r in t.general_rules]
                                      for k, t in theories.items()}})


def ablation(ctx: Context) -> Outcome:
    """Tables 5-6: directional relations, then extent ratios and distributed_along, then
    ch_ratio removed from the language and the background."""
    ds = ctx.arena().select(PAPER_CLASSES)
    labels, sets = _labels(ds), plane_sets(ds)
    classes = _evaluable(ds, labels, ctx.size.folds)
    report = Report("Feature ablation (paper Tables 5-6)")
    report.text(_dataset_text(ds, labels))
    cvs = {}
    for name, drop in ABLATIONS.items():
        cvs[name] = ctx.crossval(make_problems(ds.facts, sets, labels, drop=drop), classes,
                                 ds.groups("scene"))
    report.heading(f"Accuracy, precision and recall ({ctx.size.folds}-fold)")
    _cv_tables(report, cvs)
    report.heading("Rules and compression")
    _rule_tables(report, cvs)
    _accuracy_plot(ctx, cvs, "ablation_accuracy.png", report)
    return Outcome(report, {k: cv.to_dict() for k, cv in cvs.items()})


def robustness(ctx: Context) -> Outcome:
    """Tables 7-8: straight-staircase rules on spiral staircases; then CV with spirals."""
    ds = ctx.arena().select(PAPER_CLASSES + ("spiral_staircase",))
    labels = _labels(ds, {"spiral_staircase": "staircase"})
    sets = plane_sets(ds)
    spiral = np.array([e.cls == "spiral_staircase" for e in ds.examples.examples])
    if not spiral.any():
        raise InputError("robustness", "the simulated scenes hold no spiral staircase")
    problems = make_problems(ds.facts, sets, labels)
    with running(ctx.executor) as ex:
        [test] = ex.map(learn_and_test, [("staircase", 0, np.flatnonzero(~spiral),
                                          np.flatnonzero(spiral))], ex.share(problems),
                        desc="straight -> spiral")
    report = Report("Robustness: spiral staircases (paper Tables 7-8)")
    report.text(_dataset_text(ds, _labels(ds)))
    report.heading("Rules learned on straight staircases, tested on spiral staircases")
    report.table([["spiral staircases recognised", f"{test.counts.tp} of "
                   f"{int(spiral.sum())}", f"{100 * test.counts.recall:.2f} %"]],
                 ["", "examples", "recall"])
    _theories(report, {"staircase": test.theory}, "Staircase rules (straight only)")
    classes = _evaluable(ds, labels, ctx.size.folds)
    straight = ds.select([c for c in PAPER_CLASSES if c in ds.classes])
    cvs = {"straight only": ctx.crossval(make_problems(straight.facts, plane_sets(straight),
                                                       _labels(straight)),
                                         _evaluable(straight, _labels(straight),
                                                    ctx.size.folds),
                                         straight.groups("scene")),
           "spiral added": ctx.crossval(problems, classes, ds.groups("scene"))}
    report.heading(f"{ctx.size.folds}-fold cross-validation with spiral staircases added")
    _cv_tables(report, cvs)
    _rule_tables(report, cvs)
    _accuracy_plot(ctx, cvs, "robustness_accuracy.png", report)
    return Outcome(report, {"spiral_examples": int(spiral.sum()),
                            "spiral_recognised": test.counts.tp,
                            "spiral_recall": round(100 * test.counts.recall, 2),
                            **{k: cv.to_dict() for k, cv in cvs.items()}})


def _forest_predictions(ds: Dataset, labels: Sequence[str],
                        folds: Sequence[tuple[np.ndarray, np.ndarray]], seed: int
                        ) -> np.ndarray:
    """Held-out class predictions of a random forest on the plane-set descriptors."""
    if len(ds.descriptors) < len(labels):
        raise InputError(ds.folder or "dataset", "no plane-set descriptors (extras.json): "
                         "build the dataset with objcat experiment")
    from sklearn.ensemble import RandomForestClassifier

    x = np.array([ds.descriptors[e.id] for e in ds.examples.examples])
    y = np.asarray(labels)
    out = np.empty(len(y), dtype=object)
    for train, test in folds:
        model = RandomForestClassifier(n_estimators=200, random_state=seed, n_jobs=1)
        out[test] = model.fit(x[train], y[train]).predict(x[test])
    return out


def _per_class(labels: Sequence[str], predicted: np.ndarray, classes: Sequence[str]
               ) -> dict[str, Counts]:
    y = np.asarray(labels)
    return {c: Counts.of(y == c, predicted == c) for c in classes}


def _compare(report: Report, rules: dict[str, Counts], forest: dict[str, Counts]) -> dict:
    rows, results = [], {}
    for name, counts in (("relational rules", rules), ("random forest on descriptors", forest)):
        for cls, c in counts.items():
            rows.append([name, cls, 100 * c.accuracy, 100 * c.precision, 100 * c.recall])
        mean = {k: float(np.nanmean([getattr(c, k) for c in counts.values()]))
                for k in ("accuracy", "precision", "recall")}
        rows.append([name, "**mean**", *(100 * v for v in mean.values())])
        results[name] = {"classes": {k: {m: round(100 * getattr(c, m), 2) for m in
                                         ("accuracy", "precision", "recall")}
                                     for k, c in counts.items()},
                         "mean": {k: round(100 * v, 2) for k, v in mean.items()}}
    report.table(rows, ["method", "class", "accuracy (%)", "precision (%)", "recall (%)"])
    return results


def _rules_on_splits(ctx: Context, problems: Problems, classes: Sequence[str],
                     folds: Sequence[tuple[np.ndarray, np.ndarray]]) -> dict[str, Counts]:
    tasks = [(cls, k, tr, te) for cls in classes for k, (tr, te) in enumerate(folds)]
    with running(ctx.executor) as ex:
        results = ex.map(learn_and_test, tasks, ex.share(problems), desc="splits")
    return {cls: s.counts for cls, s in summarise(results).items()}


def nonrelational(ctx: Context) -> Outcome:
    """Table 10: rules vs a non-relational classifier, leave-one-instance-out."""
    ds = ctx.arena(scenes=ctx.size.instance_scenes, floor_classes=ARENA_CLASSES,
                   instances=ctx.size.instances).select(PAPER_CLASSES)
    labels, groups = _labels(ds), ds.groups("instance")
    instances = list(dict.fromkeys(groups))
    folds = [(np.flatnonzero(np.asarray(groups) != g), np.flatnonzero(np.asarray(groups) == g))
             for g in instances]
    owned = {c: {g for g, lab in zip(groups, labels, strict=True) if lab == c} for c in labels}
    classes = [c for c in PAPER_CLASSES if len(owned.get(c, ())) >= 2]
    report = Report("Relational rules vs a non-relational classifier (paper Table 10)")
    report.text(_dataset_text(ds, labels).split(" Folds")[0] + f". The scenes draw every "
                f"object from {ctx.size.instances} physical instances per class; each of "
                f"the {len(instances)} splits holds out every example of one instance. "
                "The baseline is a random forest (200 trees) on a fixed-length descriptor "
                "of the plane set (plane count, areas, size, area-weighted normal "
                "histograms, pairwise normal angles; objcat.experiments.descriptor).")
    rules = _rules_on_splits(ctx, make_problems(ds.facts, plane_sets(ds), labels), classes,
                             folds)
    forest = _per_class(labels, _forest_predictions(ds, labels, folds, ctx.seed), classes)
    report.heading("Leave-one-instance-out, one-vs-rest per class (counts pooled over splits)")
    results = _compare(report, rules, forest)
    plot_metric({k: {c: (v["accuracy"] / 100, 0.0) for c, v in r["classes"].items()}
                 for k, r in results.items()}, ctx.out / "nonrelational_accuracy.png")
    report.image("nonrelational_accuracy.png", "accuracy per class, leave-one-instance-out")
    return Outcome(report, {"splits": len(instances), "examples": len(labels), **results})


def mosd(ctx: Context) -> Outcome:
    """Real Kinect data: box vs cylindric objects of mOSD, scene-grouped folds."""
    if not Path(ctx.mosd).is_dir():
        raise InputError(ctx.mosd, "no mOSD learn folder (pass --mosd DIR)")
    files = scene_files(ctx.mosd)
    if ctx.size.mosd_scenes is not None:
        wanted = {f"learn{i}" for i in ctx.size.mosd_scenes}
        files = [f for f in files if f.stem in wanted]
    ds = scene_dataset(files, ctx.datasets / f"mosd-{len(files)}", ("box", "cylindric"),
                       ctx.executor)
    labels, groups = _labels(ds), ds.groups("scene")
    folds = splits(labels, "box", ctx.size.mosd_folds, ctx.seed, groups)
    problems = make_problems(ds.facts, plane_sets(ds), labels)
    report = Report("Real data: mOSD box vs cylindric")
    report.text(_dataset_text(ds, labels) + f" {ctx.size.mosd_folds} folds (the same for "
                "both methods).")
    rules = _rules_on_splits(ctx, problems, ["box", "cylindric"], folds)
    forest = _per_class(labels, _forest_predictions(ds, labels, folds, ctx.seed),
                        ["box", "cylindric"])
    results = _compare(report, rules, forest)
    theories = learn_theories(problems, ["box", "cylindric"], ctx.executor)
    _theories(report, theories, "Rules learned from all examples")
    _coverage_plot(ctx, theories, labels, "mosd_coverage.png", report)
    return Outcome(report, {"examples": len(labels), "scenes": len(files), **results})


@dataclass(frozen=True)
class Row:
    """One row of the loss decomposition: changes to the scenes (SimulationSpec fields),
    the description (DescriptionParams fields), the plane source and the learner."""

    name: str
    scenes: dict = field(default_factory=dict)
    description: dict = field(default_factory=dict)
    planes: str = "segmented"
    settings: dict = field(default_factory=dict)


BEFORE = Row("before (issue 19's starting point)",
             {"camera": "low", "catalogue": "random"},
             {"frame": "sensor", "top_view": "ours", "size_centres": (), **GRIDS["30"]})
"""The pipeline the decomposition starts from, written out so that the rows stay the
same when the defaults move."""

_MAST_NIST = {"camera": "mast", "catalogue": "nist"}
DECOMPOSITION = (
    BEFORE,
    Row("1. oracle planes (simulator parts)", planes="oracle"),
    Row("2a. gravity frame", description={"frame": "gravity"}),
    Row("2b. mast camera (pitch 20-60), sensor frame", {"camera": "mast"}),
    Row("2c. mast camera, gravity frame", {"camera": "mast"}, {"frame": "gravity"}),
    Row("3. paper bin grid (22.5 degrees)", description=GRIDS["22.5"]),
    Row("4. NIST arena elements (with 2a's gravity frame)", {"catalogue": "nist"},
        {"frame": "gravity"}),
    Row("2c + 4: mast, gravity, NIST", _MAST_NIST, {"frame": "gravity"}),
    Row("1 again on 2c + 4 (oracle planes)", _MAST_NIST, {"frame": "gravity"},
        planes="oracle"),
    Row("2c + 4 + 3 (the defaults before size bins)", _MAST_NIST,
        {"frame": "gravity", **GRIDS["22.5"]}),
    Row("1 again on 2c + 4 + 3 (oracle planes)", _MAST_NIST,
        {"frame": "gravity", **GRIDS["22.5"]}, planes="oracle"),
    Row("7. size bins on 2c + 4 + 3", _MAST_NIST,
        {"frame": "gravity", **GRIDS["22.5"], **SIZE_GRID}),
    Row("1 again on 7 (oracle planes)", _MAST_NIST,
        {"frame": "gravity", **GRIDS["22.5"], **SIZE_GRID}, planes="oracle"),
)
"""The rows of docs/experiments.md's decomposition table: each changes one thing against
BEFORE on the same seed (the mast rows also the frame, which is their question; the later
rows stack the helpful ones, each with its oracle-planes twin: 2c + 4, then the 22.5
degree grid, then size bins, row 7); ``decompose`` adds today's defaults and, last, the
learner settings and interval bins on them."""
LEARNER_ROW = {"clauselength": 8, "nodes": 5000}
"""Row 6: the learner's budget, tried on today's defaults after rows 1-5."""


def _row_options(row: Row) -> tuple[dict, BuildOptions, dict]:
    spec = {**BEFORE.scenes, **row.scenes}
    description = DescriptionParams(**{**BEFORE.description, **row.description})
    return spec, replace(ARENA_BUILD, description=description, planes=row.planes), \
        dict(row.settings)


def decompose(ctx: Context) -> Outcome:
    """Issue 19's loss decomposition: noise-0 CV of the five classes, one change per row
    against the starting pipeline, then today's defaults; the same scenes and folds."""
    rows = list(DECOMPOSITION) + [Row("today's defaults (2c + 4 + 3 + 7)"),
                                  Row("6. today's defaults, clauselength 8, nodes 5000",
                                      settings=LEARNER_ROW),
                                  Row("8. today's defaults, interval bins",
                                      settings={"intervals": True})]
    report = Report("Decomposition of the loss against the paper (no noise)")
    table, results = [], {}
    for row in rows:
        if "today's defaults" in row.name:
            ds, settings = ctx.arena(), dict(row.settings)
        else:
            spec, options, settings = _row_options(row)
            ds = ctx.arena(options, **spec)
        ds = ds.select(PAPER_CLASSES)
        labels = _labels(ds)
        problems = make_problems(ds.facts, plane_sets(ds), labels, {"noise": 0, **settings})
        cv = ctx.crossval(problems, _evaluable(ds, labels, ctx.size.folds),
                          ds.groups("scene"))
        mean = cv.mean
        per_class = "; ".join(f"{c} {100 * s.precision:.0f}/{100 * s.recall:.0f}/"
                              f"{s.rules:.0f}" for c, s in cv.classes.items())
        table.append([row.name, len(labels), *(100 * mean[k] for k in
                                               ("accuracy", "precision", "recall")),
                      per_class])
        results[row.name] = {"examples": len(labels), **cv.to_dict()}
    report.text(f"Seed {ctx.seed}, {ctx.size.scenes} arena scenes, {ctx.size.folds} "
                "scene-grouped folds, noise 0. Per class: precision / recall / general "
                "rules per theory.")
    report.table(table, ["row", "examples", "accuracy", "precision", "recall",
                         "per class P/R/rules"])
    return Outcome(report, results)


def recursion(ctx: Context) -> Outcome:
    """The paper's Metagol experiment (:mod:`objcat.experiments.recursion`)."""
    from objcat.experiments import recursion as rec
    report = Report("Recursion: meta-interpretive learning vs the ALEPH-style learner")
    results = rec.run(ctx.out, ctx.size.angle_scenes, ctx.size.folds, ctx.seed, ctx.datasets,
                      ctx.executor, report)
    return Outcome(report, results)


def extensions(ctx: Context) -> Outcome:
    """The paper's two extensions: interval bins (``--intervals``) against single bins, and
    one multi-class theory (``objcat.ilp.multiclass``) against one-vs-rest."""
    ds = ctx.arena().select(PAPER_CLASSES)
    labels = _labels(ds)
    ds = ds.select(_evaluable(ds, labels, ctx.size.folds))
    labels, sets = _labels(ds), plane_sets(ds)
    classes = sorted(set(labels))
    report = Report("Extensions: interval bins and one multi-class theory")
    report.text(_dataset_text(ds, labels))
    cvs = {}
    for name, changes in (("single bins", {}), ("interval bins", {"intervals": True})):
        problems = make_problems(ds.facts, sets, labels, changes)
        cvs[name] = ctx.crossval(problems, classes, ds.groups("scene"))
    report.heading(f"Interval bins ({ctx.size.folds}-fold)")
    _cv_tables(report, cvs)
    _accuracy_plot(ctx, cvs, "extensions_accuracy.png", report)
    _rule_tables(report, cvs)
    multi = compare_multiclass(make_problems(ds.facts, sets, labels), ctx.size.folds,
                               ctx.seed, ds.groups("scene"), ctx.executor)
    report.heading("One multi-class theory against one-vs-rest (same folds)")
    report.table(multi.rows(), ["class", "one-vs-rest accuracy %", "multi-class accuracy %",
                                "one-vs-rest rules", "multi-class rules"])
    report.text("One-vs-rest with the decision list's default class for the examples no "
                f"rule covers: {multi.to_dict()['correct']['one_vs_rest_default']} % given "
                "their class.")
    return Outcome(report, {"examples": len(labels), **{k: cv.to_dict() for k, cv in cvs.items()},
                            "multiclass": multi.to_dict()})


EXPERIMENTS: dict[str, Callable[[Context], Outcome]] = {
    "noise": noise, "background": background, "ablation": ablation,
    "robustness": robustness, "nonrelational": nonrelational, "mosd": mosd,
    "decompose": decompose, "recursion": recursion, "extensions": extensions}


def run_experiment(name: str, out: str | os.PathLike[str], size: str = "small", seed: int = 0,
                   executor: Executor | None = None, cache: str | os.PathLike[str] | None = None,
                   mosd_dir: str | os.PathLike[str] | None = None) -> Outcome:
    """Run one experiment; writes OUT/report.md, report.html, results.json and plots."""
    if name not in EXPERIMENTS:
        raise InputError("experiment", f"unknown experiment {name!r} (one of "
                         f"{', '.join(EXPERIMENTS)})")
    if size not in SIZES:
        raise InputError("--size", f"must be one of {', '.join(SIZES)}, got {size!r}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    ctx = Context(out, SIZES[size], seed, executor or Executor(),
                  Path(cache) if cache else None, Path(mosd_dir) if mosd_dir else default_mosd())
    with running(ctx.executor):
        outcome = EXPERIMENTS[name](ctx)
    outcome.report.write(out)
    atomic_write_text(out / "results.json",
                      to_json({"experiment": name, "size": size, "seed": seed,
                               **outcome.results}, indent=1) + "\n")
    return outcome


def headline(outcome: Outcome) -> list[tuple[str, str]]:
    """The mean accuracy/precision/recall lines of an outcome's results, for the CLI."""
    rows = []
    for key, value in outcome.results.items():
        if isinstance(value, dict) and isinstance(value.get("mean"), dict):
            mean = value["mean"]
            rows.append((key, json.dumps({k: mean.get(k) for k in
                                          ("accuracy", "precision", "recall")})))
    return rows


def demo(out: str | os.PathLike[str], seed: int = 0) -> Outcome:
    """``objcat demo``'s part: a small ``noise`` run on fresh scenes; prints the rules."""
    outcome = run_experiment("noise", out, "demo", seed)
    print(f"PLOCRL on {outcome.results['examples']} examples from freshly simulated arena "
          f"scenes (report: {Path(out) / 'report.md'})")
    for name, rules in outcome.results["rules"].items():
        staircase = rules.get("staircase") or ["(no general rule: too few staircases)"]
        print(f"learned staircase rules, {name}:")
        for clause in staircase:
            print(f"  {clause}")
    return outcome
