"""The import graph of ``src/objcat`` points one way (DESIGN.md, CONTRIBUTING.md).

Every import counts, at module level or inside a function (a command's stage imports
are deferred for start-up time, not to hide a dependency). A stage may import its own
layer's modules and the layers below; ``<stage>/commands.py`` (a stage's subcommands) and
``demo.py`` belong to the command line, which sits above every stage.
"""

from __future__ import annotations

import ast
from collections import defaultdict
from pathlib import Path

import objcat

ROOT = Path(objcat.__file__).parent

#: Bottom first. A name is a top-level module or a stage folder of ``objcat``.
LAYERS: tuple[frozenset[str], ...] = tuple(frozenset(layer) for layer in (
    {"errors", "lazy", "threads", "runtime", "console"},   # shared plumbing
    {"camera"},                                            # intrinsics and projection
    {"cloud", "geometry"},                                 # the shared values and maths
    {"parallel"},                                          # the execution layer
    {"io"},                                                # files in and out
    {"sensors"},                                           # noise models, simulator
    {"scenes"},                                            # procedural scenes, ground truth
    {"segment"},                                           # planes, supports, clusters
    {"prolog"},                                            # terms, reader, writer
    {"ilp"},                                               # the learners (no planes)
    {"relational"},                                        # plane facts, datasets, ALEPH
    {"shape"},                                             # descriptors, model databases
    {"scene"},                                             # the scene pipeline
    {"experiments"},                                       # cross-validation, the papers
    {"label"},                                             # the labelling app
    {"cli", "commands", "__main__", "__init__"},           # the command line, the package
))
RANK = {name: rank for rank, layer in enumerate(LAYERS) for name in layer}


def unit(path: Path) -> str:
    """The layer unit of a source file: its stage folder or top-level module, except
    that commands modules and the demo are part of the command line."""
    rel = path.relative_to(ROOT)
    if rel.name.endswith("commands.py") or rel.as_posix() in (
            "demo.py", "scene/demo_scene.py", "scene/detect_demo.py"):
        return "commands"
    return rel.parts[0] if len(rel.parts) > 1 else rel.stem


def imported_units(path: Path) -> set[str]:
    out = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names = ([f"objcat.{a.name}" for a in node.names] if node.module == "objcat"
                     else [node.module])
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        else:
            continue
        for name in names:
            parts = name.split(".")
            if parts[0] != "objcat" or len(parts) == 1:
                continue
            target = ROOT.joinpath(*parts[1:])
            if target.with_suffix(".py").is_file() and target.name == "commands":
                out.add("commands")
            elif parts[1] in RANK or (ROOT / parts[1]).is_dir() or \
                    (ROOT / f"{parts[1]}.py").is_file():
                out.add(parts[1])
    return out


def graph() -> dict[str, dict[str, list[str]]]:
    """unit -> imported unit -> files that import it."""
    edges: dict[str, dict[str, list[str]]] = defaultdict(lambda: defaultdict(list))
    for path in sorted(ROOT.rglob("*.py")):
        source = unit(path)
        for target in imported_units(path) - {source}:
            edges[source][target].append(path.relative_to(ROOT).as_posix())
    return edges


def test_every_unit_has_a_layer():
    units = {unit(p) for p in ROOT.rglob("*.py")}
    assert units - set(RANK) == set(), "add new stages or modules to LAYERS"


def test_no_import_points_upward():
    upward = [f"{files[0]}: {source} imports {target}"
              for source, targets in graph().items() for target, files in targets.items()
              if RANK[target] > RANK[source]]
    assert upward == []


def test_no_cycle_between_units():
    edges = graph()
    state: dict[str, int] = {}   # 1 on the current path, 2 done
    cycles = []

    def visit(node: str, path: list[str]) -> None:
        state[node] = 1
        for target in edges.get(node, {}):
            if state.get(target) == 1:
                cycles.append(" -> ".join(path[path.index(target):] + [node, target]))
            elif target not in state:
                visit(target, path + [node])
        state[node] = 2

    for node in sorted(edges):
        if node not in state:
            visit(node, [])
    assert cycles == []
