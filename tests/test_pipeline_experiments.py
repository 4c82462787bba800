"""Cross-validation and the PLOCRL experiments, end to end from simulated and real scenes."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from objcat.cli import main
from objcat.errors import InputError
from objcat.experiments.crossval import Counts, crossvalidate, splits
from objcat.experiments.data import PAPER_CLASSES, SimulationSpec, open_dataset, simulated_dataset
from objcat.experiments.descriptor import SIZE, plane_set_descriptor
from objcat.experiments.experiments import run_experiment
from objcat.experiments.problems import make_problems, modes, plane_sets
from objcat.parallel import Executor
from objcat.scenes.generate import ARENA, floor_object, scene_rng


@pytest.fixture(scope="session")
def cache(tmp_path_factory) -> Path:
    """One dataset cache for every test: each small dataset is simulated once."""
    return tmp_path_factory.mktemp("datasets")


@pytest.fixture(scope="session")
def arena(cache):
    spec = SimulationSpec(scenes=12, seed=0, objects=(3, 4))
    return simulated_dataset(spec, cache / spec.name)


def test_counts_and_metrics():
    c = Counts.of(np.array([1, 1, 0, 0, 1], bool), np.array([1, 0, 0, 1, 1], bool))
    assert (c.tp, c.fp, c.tn, c.fn) == (2, 1, 1, 1)
    assert c.accuracy == pytest.approx(0.6) and c.precision == pytest.approx(2 / 3)
    assert np.isnan(Counts(0, 0, 3, 0).precision)


def test_splits_stratified_and_grouped():
    labels = ["a"] * 12 + ["b"] * 18
    groups = [f"s{i // 3}" for i in range(30)]
    folds = splits(labels, "a", 3, seed=0, groups=groups)
    assert sorted(np.concatenate([te for _, te in folds]).tolist()) == list(range(30))
    for train, test in folds:
        assert not {groups[i] for i in train} & {groups[i] for i in test}
        assert any(labels[i] == "a" for i in test)
    with pytest.raises(InputError, match="folds"):
        splits(labels, "a", 20, seed=0)


def test_descriptor_ignores_plane_order(arena):
    from objcat.io.clouds import read_cloud
    from objcat.segment import segment_planes
    scene = arena.examples.scenes[0]
    planes = segment_planes(read_cloud(scene.file), scene=scene.number).planes[:4]
    a, b = plane_set_descriptor(planes), plane_set_descriptor(planes[::-1])
    assert a.shape == (SIZE,) and np.allclose(a, b) and a[0] == len(planes)


def test_instances_repeat_across_scenes():
    config = ARENA.__class__(**{**ARENA.__dict__, "floor_classes": ("box",), "instances": 1})
    first = floor_object(config, scene_rng(0, 0))
    second = floor_object(config, scene_rng(0, 7))
    assert first.params["instance"] == second.params["instance"] == "box/0"
    assert np.allclose(first.size, second.size)
    fresh = floor_object(ARENA, scene_rng(0, 0))
    assert "instance" not in fresh.params


def test_dataset_from_scenes_is_labelled_and_cached(arena, cache):
    assert set(arena.classes) <= set(PAPER_CLASSES) | {"spiral_staircase"}
    assert len(arena.examples.examples) == len(arena.descriptors) == len(arena.instances)
    again = simulated_dataset(SimulationSpec(scenes=12, seed=0, objects=(3, 4)),
                              arena.folder)
    assert again.examples == arena.examples and again.facts == arena.facts


def test_dataset_build_on_arena_scans_gives_the_experiments_dataset(arena, tmp_path, capsys):
    """No flags: `objcat dataset build` sees the sidecars' arena family and builds with the
    experiments' options, so `objcat crossval` on it gives the experiments' numbers."""
    from objcat.relational.dataset import load_dataset

    assert main(["dataset", "build", str(arena.folder / "scenes"), "--out",
                 str(tmp_path / "ds"), "--json"]) == 0
    capsys.readouterr()
    examples, facts = load_dataset(tmp_path / "ds")
    assert facts == arena.facts
    assert examples.segmentation == arena.examples.segmentation
    assert examples.description == arena.examples.description
    assert [(e.cls, e.scene, e.planes) for e in examples.examples] == \
        [(e.cls, e.scene, e.planes) for e in arena.examples.examples]


def test_modes_drop_features():
    full = [str(m) for m in modes("box")]  # Mode values, built without Prolog text
    ablated = [str(m) for m in modes("box", drop=("dr_xy", "dr_xz"))]
    assert any("dr_xy" in m for m in full) and not any("dr_" in m for m in ablated)
    reuse = [str(m) for m in modes("staircase", concepts=("step",), planes=False)]
    assert reuse[0].startswith("modeh") and any("step(+planeset)" in m for m in reuse)
    assert not any("angle" in m for m in reuse)


def test_crossval_same_numbers_in_process_and_on_workers(arena):
    ds = arena.select(["ramp", "wall", "box", "staircase"])
    labels = [e.cls for e in ds.examples.examples]
    problems = make_problems(ds.facts, plane_sets(ds), labels)
    local = crossvalidate(problems, ["ramp"], folds=2, seed=1, groups=ds.groups("scene"))
    with Executor(workers=2) as ex:
        remote = crossvalidate(problems, ["ramp"], folds=2, seed=1,
                               groups=ds.groups("scene"), executor=ex)
    assert [f.counts for f in local.folds] == [f.counts for f in remote.folds]
    assert [f.theory.to_prolog() for f in local.folds] == \
        [f.theory.to_prolog() for f in remote.folds]
    total = local.classes["ramp"].counts
    assert total.tp + total.fp + total.tn + total.fn == len(labels)


def test_crossval_command_json(arena, capsys):
    assert main(["crossval", str(arena.folder), "--classes", "ramp", "wall", "--folds", "2",
                 "--group-by", "scene", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {"classes", "mean", "seconds"}
    for stats in out["classes"].values():
        assert {"accuracy", "precision", "recall", "accuracy_std", "rules",
                "compression"} <= set(stats)
        assert 0 <= stats["accuracy"] <= 100
    assert set(out["mean"]) == {"accuracy", "precision", "recall"}


def test_multiclass_crossval_and_learn_commands(arena, tmp_path, capsys):
    assert main(["crossval", str(arena.folder), "--classes", "ramp", "wall", "box",
                 "--folds", "2", "--group-by", "scene", "--multiclass", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out["classes"]) == {"box", "ramp", "wall"}
    correct = out["correct"]
    # the decision list gives every example a class; one-vs-rest leaves some uncovered
    assert correct["one_vs_rest"] <= correct["one_vs_rest_default"]
    for stats in out["classes"].values():
        assert 0 <= stats["multiclass_accuracy"] <= 100
        assert stats["multiclass_rules"] <= stats["one_vs_rest_rules"]
    rules = tmp_path / "all.pl"
    assert main(["learn", str(arena.folder), "--multiclass", "--out", str(rules),
                 "--json"]) == 0
    learned = json.loads(capsys.readouterr().out)
    assert learned["default"] in set(learned["rules_per_class"])
    text = rules.read_text()
    assert all(r["clause"] in text for r in learned["rules"])
    assert text.rstrip().endswith(f"class_of(A,{learned['default']}).")
    assert main(["learn", str(arena.folder), "--multiclass", "--class", "box",
                 "--out", str(rules)]) == 2


def test_crossval_command_bad_input(tmp_path, arena, capsys):
    assert main(["crossval", str(tmp_path)]) == 2
    assert "examples.json" in capsys.readouterr().err
    assert main(["crossval", str(arena.folder), "--classes", "chair"]) == 2
    assert "chair" in capsys.readouterr().err


@pytest.mark.parametrize("name", ["noise", "ablation", "robustness", "background",
                                  "nonrelational", "extensions"])
def test_experiment_small_writes_report(name, tmp_path, cache):
    outcome = run_experiment(name, tmp_path, "small", seed=0, cache=cache)
    report = (tmp_path / "report.md").read_text()
    assert report.startswith("# ") and "| class |" in report.replace("| setting | class |",
                                                                     "| class |") \
        or "| method | class |" in report
    assert (tmp_path / "report.html").read_text().startswith("<!DOCTYPE html>")
    assert list(tmp_path.glob("*.png"))
    results = json.loads((tmp_path / "results.json").read_text())
    assert results["experiment"] == name and outcome.results


@pytest.mark.slow
def test_recursion_experiment_small(tmp_path, cache):
    outcome = run_experiment("recursion", tmp_path, "small", seed=0, cache=cache)
    results = outcome.results
    assert results["examples"] > 20 and results["staircases"] >= 3
    assert {"mil", "aleph", "program", "invented", "swi_agrees"} <= set(results)
    assert "accuracy" in results["mil"] and "accuracy" in results["aleph"]
    assert results["swi_agrees"] in (True, None)
    assert (tmp_path / "recursion_steps.png").is_file()
    assert "Recursion" in (tmp_path / "report.md").read_text()


def test_noise_report_prints_rules_and_is_reproducible(tmp_path, cache):
    run_experiment("noise", tmp_path / "a", "small", seed=0, cache=cache)
    run_experiment("noise", tmp_path / "b", "small", seed=0, cache=cache)
    a = json.loads((tmp_path / "a" / "results.json").read_text())
    b = json.loads((tmp_path / "b" / "results.json").read_text())
    a["no noise"].pop("seconds"), b["no noise"].pop("seconds")
    a[next(k for k in a if k.startswith("noise "))].pop("seconds")
    b[next(k for k in b if k.startswith("noise "))].pop("seconds")
    assert a == b
    assert ":- member(" in (tmp_path / "a" / "report.md").read_text()
    assert (tmp_path / "a" / "noise_coverage.png").read_bytes() == \
        (tmp_path / "b" / "noise_coverage.png").read_bytes()


def test_mosd_experiment_on_real_scenes(tmp_path, mosd_learn, cache):
    outcome = run_experiment("mosd", tmp_path, "small", seed=0, cache=cache,
                             mosd_dir=mosd_learn)
    rules = outcome.results["relational rules"]["classes"]
    assert set(rules) == {"box", "cylindric"}
    assert 0 <= rules["box"]["accuracy"] <= 100
    assert "random forest on descriptors" in outcome.results
    ds = open_dataset(cache / "mosd-8")
    assert {e.cls for e in ds.examples.examples} == {"box", "cylindric"}


def test_decomposition_rows_change_one_thing_against_before():
    from objcat.experiments.experiments import BEFORE, DECOMPOSITION, _row_options
    from objcat.relational.params import DescriptionParams

    spec, options, settings = _row_options(BEFORE)
    assert spec == {"camera": "low", "catalogue": "random"} and settings == {}
    assert options.description == DescriptionParams() and options.planes == "segmented"
    for row in DECOMPOSITION[1:]:
        row_spec, row_options, _ = _row_options(row)
        changed = {k for k in spec if row_spec[k] != spec[k]}
        changed |= {f for f in ("frame", "top_view", "theta_centres", "size_centres")
                    if getattr(row_options.description, f) != getattr(options.description, f)}
        changed |= {"planes"} if row_options.planes != options.planes else set()
        assert changed, row.name


@pytest.mark.slow
def test_decompose_small(tmp_path, cache):
    from objcat.experiments.experiments import DECOMPOSITION

    outcome = run_experiment("decompose", tmp_path, "small", seed=0, cache=cache)
    assert len(outcome.results) == len(DECOMPOSITION) + 3   # defaults, learner, intervals
    assert "| row |" in (tmp_path / "report.md").read_text()
