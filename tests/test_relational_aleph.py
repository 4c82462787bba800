"""ALEPH files: they load in real SWI-Prolog without warnings and answer as Python does."""

from __future__ import annotations

import shutil
import subprocess
from itertools import permutations
from pathlib import Path

import pytest
from relational_helpers import box_faces, plane, rectangle, wall

from objcat.errors import InputError
from objcat.prolog import Struct, list_items, parse_text, read_file
from objcat.relational.aleph import (
    OPTIONAL_PREDICATES,
    PLANE_MODES,
    background_text,
    write_aleph,
)
from objcat.relational.describe import PREDICATES, describe
from objcat.relational.examples import Example, ExampleSet
from objcat.relational.facts import Fact, FactBase, fact_from_term, read_facts
from objcat.relational.params import DescriptionParams

SWIPL = shutil.which("swipl")
pytestmark = pytest.mark.skipif(SWIPL is None, reason="swipl not installed")

# Stands in for ALEPH's own directive handlers (ALEPH is not installed): record them.
HARNESS = """
:- dynamic recorded_mode/3, recorded_determination/2, recorded_setting/2.
modeh(Recall, Mode) :- assertz(recorded_mode(h, Recall, Mode)).
modeb(Recall, Mode) :- assertz(recorded_mode(b, Recall, Mode)).
determination(P, Q) :- assertz(recorded_determination(P, Q)).
set(Name, Value) :- assertz(recorded_setting(Name, Value)).
"""
PRELOADS = {"plain": "true", "lists imported": "use_module(library(lists))",
            "subset autoloaded": "subset([a], [a, b])"}


def staircase(scene: int) -> list:
    risers = [plane(rectangle((0.0, 0.8), (0.3 - 0.2 * k, 0.5 - 0.2 * k), 2.0 + 0.3 * k),
                    2 * k + 1, scene, first=2000 * k) for k in range(2)]
    treads = [plane(rectangle((0.0, 0.8), 0.3 - 0.2 * k, (2.0 + 0.3 * k, 2.3 + 0.3 * k)),
                    2 * k + 2, scene, first=2000 * k + 1000) for k in range(2)]
    return [risers[0], treads[0], risers[1], treads[1]]


@pytest.fixture(scope="module")
def dataset() -> tuple[ExampleSet, FactBase]:
    scenes = [box_faces(0) + [wall(0, 4)], box_faces(1), staircase(2)]
    facts = FactBase()
    for planes in scenes:
        facts.extend(describe(planes))
    data = ExampleSet()
    for key in ("s0", "s1", "s2"):
        data = data.add_scene(key, f"{key}.pcd")
    data = data.with_examples([
        Example("box", "s0", (1, 2, 3), "ground_truth"), Example("wall", "s0", (4,), "user"),
        Example("box", "s1", (1, 2, 3), "ground_truth"),
        Example("staircase", "s2", (1, 2, 3, 4), "ground_truth"),
        Example("staircase", "s2", (1, 2, 3), "subset")])
    return data, facts


@pytest.fixture(scope="module")
def files(dataset, tmp_path_factory) -> dict[str, dict[str, Path]]:
    out = tmp_path_factory.mktemp("aleph")
    written = write_aleph(*dataset, out, subsets=True)
    (out / "harness.pl").write_text(HARNESS)
    return {w.cls: {"b": w.background, "f": w.positives, "n": w.negatives} for w in written}


def swipl(goal: str) -> subprocess.CompletedProcess:
    return subprocess.run([SWIPL, "-q", "-f", "none", "-g", goal, "-t", "halt"],
                          capture_output=True, text=True, timeout=120)


def load_goal(paths: dict[str, Path], preload: str = "true") -> str:
    harness = paths["b"].parent / "harness.pl"
    return (f"{preload}, consult('{harness}'), consult('{paths['b']}'), "
            f"pos:consult('{paths['f']}'), neg:consult('{paths['n']}')")


def query(paths: dict[str, Path], goal: str, preload: str = "true") -> list:
    """Run ``goal`` after loading the three files; it prints clauses; parse them."""
    done = swipl(f"{load_goal(paths, preload)}, {goal}")
    assert done.returncode == 0 and done.stderr == "", done.stderr
    return [c.term for c in parse_text(done.stdout)]


def print_all(goal: str, template: str | None = None) -> str:
    """Prolog that prints ``template`` (default: the goal) for every answer of ``goal``."""
    return f"forall({goal}, (writeq({template or goal}), write('.'), nl))"


@pytest.mark.parametrize("preload", PRELOADS.values(), ids=PRELOADS.keys())
def test_files_load_without_warnings(files, preload):
    for paths in files.values():
        done = swipl(f"{load_goal(paths, preload)}, findall(S, subset(S, [a, b, c]), L), "
                     "length(L, N), writeq(N), nl")
        assert done.stderr == "" and done.returncode == 0, done.stderr
        assert done.stdout.strip() == "8"  # our subset/2 enumerates 2^3 sub-sets


def test_background_facts_equal_the_python_facts(files, dataset):
    _, facts = dataset
    arities = {"plane": 1, "angle": 3, "dr_xy": 3, "dr_xz": 3}
    goals = [print_all(f"{p}({', '.join('ABC'[:arities.get(p, 2)])})") for p in PREDICATES]
    answers = query(files["box"], ", ".join(goals))
    assert FactBase(fact_from_term(t) for t in answers) == facts
    ours = read_facts(files["box"]["b"])  # and our reader agrees
    assert FactBase(f for f in ours if f.pred in PREDICATES) == facts
    assert set(ours) - set(facts) == {Fact("subset", ((), ()))}  # the definition's fact


def test_examples_are_one_vs_rest(files, dataset):
    data, _ = dataset
    for cls, paths in files.items():
        pos = query(paths, print_all(f"pos:'{cls}'(S)", f"'{cls}'(S)"))
        neg = query(paths, print_all(f"neg:'{cls}'(S)", f"'{cls}'(S)"))
        assert [list(list_items(t.args[0])) for t in pos] == [
            data.plane_ids(e) for e in data.examples if e.cls == cls]
        assert len(neg) == len(data.examples) - len(pos)
        assert all(t.functor == cls for t in pos + neg)


def test_plane_set_predicates_agree_with_python(files, dataset):
    data, _ = dataset
    answers = query(files["staircase"], print_all(
        "(pos:staircase(S), n_of_parts(S, N), findall(X, subset(X, S), L), length(L, K), "
        "(intersect(S, [pl02_4, pl09_9]) -> I = yes ; I = no), "
        "(intersect(S, S) -> J = yes ; J = no))", "answer(S, N, K, I, J)"))
    got = [(list(list_items(t.args[0])), *t.args[1:5]) for t in answers]
    examples = [data.plane_ids(e) for e in data.examples if e.cls == "staircase"]
    # Only the whole staircase holds its second tread pl02_4.
    assert got == [(ids, len(ids), 2 ** len(ids), "yes" if "pl02_4" in ids else "no", "no")
                   for ids in examples]
    assert [g[3] for g in got] == ["yes", "no"]


RULE = """covered(S) :- member(C, S), member(D, S), angle(C, D, '90+-15'),
    member(E, S), angle(E, C, '90+-15'), angle(E, D, '90+-15').
"""


def test_a_paper_style_rule_covers_the_same_examples(files, dataset, tmp_path):
    """Three mutually perpendicular planes: SWI-Prolog and Python agree on the cover."""
    data, facts = dataset
    rule = tmp_path / "rule.pl"
    rule.write_text(RULE)
    answers = query(files["box"], f"consult('{rule}'), " + print_all(
        "(member(M, [pos, neg]), M:box(S), once(covered(S)))", "S"))
    covered = {list_items(t) for t in answers}
    perpendicular = {f.args[:2] for f in facts.get("angle", None, None, "90+-15")}

    def python_covers(ids):
        return any({(c, d), (e, c), (e, d)} <= perpendicular
                   for c, d, e in permutations(ids, 3))

    expected = {tuple(ids) for ids in map(data.plane_ids, data.examples)
                if python_covers(ids)}
    assert covered == expected
    assert {("pl00_1", "pl00_2", "pl00_3"), ("pl01_1", "pl01_2", "pl01_3")} <= covered


def test_modes_determinations_and_settings_are_recorded(files):
    answers = query(files["box"], print_all("recorded_mode(K, R, M)") + ", " +
                    print_all("recorded_determination(P, Q)"))
    modes = [t for t in answers if t.functor == "recorded_mode"]
    dets = [t for t in answers if t.functor == "recorded_determination"]
    assert modes[0].args[:2] == ("h", 1)
    assert modes[0].args[2] == Struct("box", (Struct("+", ("planeset",)),))
    body = {t.args[2].functor for t in modes[1:]}
    # optional predicates (size) get a mode only when the description made their facts
    assert body >= {m.name for m in PLANE_MODES
                    if m.name not in OPTIONAL_PREDICATES} | {"subset", "intersect"}
    assert not body & set(OPTIONAL_PREDICATES)
    angle = next(t for t in modes if t.args[2].functor == "angle")
    assert angle.args[1] == "*" and angle.args[2].args[2] == Struct("#", ("anglebin",))
    assert len(dets) == len(modes) - 1
    assert all(t.args[0] == Struct("/", ("box", 1)) for t in dets)


def test_only_planes_of_examples_go_to_the_background(dataset, tmp_path):
    data, facts = dataset
    extra = describe([wall(5, 1)])  # a plane no example names
    written = write_aleph(data, FactBase(list(facts) + list(extra)), tmp_path, ["wall"])
    terms = [c.term for c in read_file(written[0].background)]
    assert not any("pl05_1" in str(t) for t in terms)


def test_unknown_class_and_missing_facts_are_input_errors(dataset, tmp_path):
    data, facts = dataset
    with pytest.raises(InputError, match="no examples of class 'chair'"):
        write_aleph(data, facts, tmp_path, ["chair"])
    with pytest.raises(InputError, match="without facts"):
        write_aleph(data, FactBase(f for f in facts if f.args[0] != "pl02_4"), tmp_path)


def test_the_ilp_reader_reads_the_files(files, dataset):
    """The learner (objcat.ilp, when present) reads the same modes and examples."""
    problem = pytest.importorskip("objcat.ilp.problem")
    data, _ = dataset
    stem = files["staircase"]["b"].with_suffix("")
    loaded = problem.Problem.from_files(stem)
    assert [m.key for m in loaded.body_modes()][:3] == [("member", 2), ("n_of_parts", 2),
                                                        ("distributed_along", 2)]
    assert len(loaded.positives) == sum(e.cls == "staircase" for e in data.examples)


def test_size_mode_is_written_exactly_when_size_facts_exist():
    plain = background_text("wall", describe([wall()]))
    sized = background_text("wall", describe([wall()], DescriptionParams(size_centres=(1.0, 2.0))))
    assert "size(+plane" not in plain and ":- dynamic" in plain and "size/2" in plain
    assert ":- modeb(1, size(+plane, #sizebin))." in sized and "size(pl00_1,'2+-0.25')." in sized
