"""Synthetic plane-set problems with known ground truth, for tests and benchmarks.

Scenes of a rescue arena reduced to what the learner sees: each object (wall, step,
staircase, box, pitch/roll ramp) is a set of planes with normals and centroids drawn
from its class geometry plus angular noise and a random yaw, and every scene adds a few
clutter planes. Facts follow the paper's vocabulary (quoted binned atoms): the angle
between two planes' normals (``angle/3``, 30 degree bins), the normal's inclination from
the vertical (``incl/2``), and the direction from one plane's centroid to another's in
the front view (``dr_xy/3``) and the top view (``dr_xz/3``). Seeded: the same seed gives
the same problem. This stands in for the simulator's datasets until those exist.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from objcat.ilp.problem import Mode, Problem
from objcat.prolog import Struct, make_list

CLASSES = ("wall", "step", "staircase", "box", "ramp")
UP = np.array([0.0, -1.0, 0.0])   # optical frame: y points down


@dataclass(frozen=True)
class PlaneSetData:
    facts: list            # ground background atoms
    examples: list         # (class name, plane-set list term)


def _bin(deg: float, width: float = 30.0) -> str:
    centre = int(round(deg / width) * width)
    return f"{centre}+-{int(width // 2)}"


def _rot_y(yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _object(cls: str, rng: np.random.Generator) -> list[tuple[np.ndarray, np.ndarray]]:
    """(normal, centroid) of each plane of one object, in an object frame (metres)."""
    riser, tread = np.array([0, 0, -1.0]), UP.copy()
    if cls == "wall":
        return [(riser, np.array([0, -0.75, 0.0]))]
    if cls == "step":
        h = rng.uniform(0.15, 0.3)
        return [(riser, np.array([0, -h / 2, 0])), (tread, np.array([0, -h, 0.15]))]
    if cls == "staircase":
        out, h = [], rng.uniform(0.15, 0.25)
        for k in range(int(rng.integers(3, 6))):
            if k % 2 == 0:
                out.append((riser, np.array([0, -h * (k // 2 + 0.5), 0.3 * (k // 2)])))
            else:
                out.append((tread, np.array([0, -h * (k // 2 + 1), 0.3 * (k // 2) + 0.15])))
        return out
    if cls == "box":
        planes = [(riser, np.array([0, -0.2, 0])), (np.array([-1.0, 0, 0]),
                                                    np.array([-0.25, -0.2, 0.25]))]
        planes.append((tread, np.array([0, -0.4, 0.25])))
        return planes[: int(rng.integers(2, 4))] if rng.random() < 0.3 else planes
    tilt = np.radians(rng.uniform(20, 40))
    if rng.random() < 0.5:    # pitch ramp: rises away from the sensor
        normal = np.array([0, -np.cos(tilt), -np.sin(tilt)])
    else:                     # roll ramp: tilted sideways
        normal = np.array([np.sin(tilt), -np.cos(tilt), 0])
    return [(normal, np.array([0, -0.2, 0.5]))]


def _jitter(normal: np.ndarray, rng: np.random.Generator, deg: float) -> np.ndarray:
    n = normal + rng.normal(0, np.radians(deg), 3)
    return n / np.linalg.norm(n)


def _direction(a: np.ndarray, b: np.ndarray, axes: tuple[int, int]) -> str:
    """Where b lies seen from a: east = +x; north = up (-y) in front, far (+z) on top."""
    d = b - a
    dx, dv = d[axes[0]], (-d[1] if axes[1] == 1 else d[2])
    if np.hypot(dx, dv) < 0.12:
        return "connected"
    if abs(dx) >= abs(dv):
        return "east" if dx > 0 else "west"
    return "north" if dv > 0 else "south"


def generate(n_examples: int = 900, seed: int = 0, clutter: int = 3,
             noise_deg: float = 5.0) -> PlaneSetData:
    rng = np.random.default_rng(seed)
    facts, examples = [], []
    for scene in range(n_examples):
        cls = CLASSES[scene % len(CLASSES)]
        rot = _rot_y(rng.uniform(-0.6, 0.6))
        origin = np.array([rng.uniform(-1, 1), 0.5, rng.uniform(1.5, 4)])
        planes = [(rot @ n, origin + rot @ c) for n, c in _object(cls, rng)]
        n_obj = len(planes)
        for _ in range(int(rng.integers(0, clutter + 1))):
            planes.append((rng.normal(size=3), origin + rng.uniform(-2, 2, 3)))
        normals = np.array([_jitter(n / np.linalg.norm(n), rng, noise_deg) for n, _ in planes])
        cents = np.array([c for _, c in planes])
        ids = [f"pl{scene:03d}_{k}" for k in range(len(planes))]
        for k, pid in enumerate(ids):
            incl = np.degrees(np.arccos(np.clip(abs(normals[k] @ UP), -1, 1)))
            facts.append(Struct("incl", (pid, _bin(incl))))
            for j, qid in enumerate(ids):
                if j == k:
                    continue
                ang = np.degrees(np.arccos(np.clip(normals[k] @ normals[j], -1, 1)))
                facts.append(Struct("angle", (pid, qid, _bin(ang))))
                facts.append(Struct("dr_xy", (pid, qid, _direction(cents[k], cents[j], (0, 1)))))
                facts.append(Struct("dr_xz", (pid, qid, _direction(cents[k], cents[j], (0, 2)))))
        examples.append((cls, make_list(ids[:n_obj])))
    return PlaneSetData(facts, examples)


MODES = tuple(Mode.of(recall, name, *args) for recall, name, *args in (
    (1, "n_of_parts", "+planeset", "#int"),
    ("*", "member", "-plane", "+planeset"),
    (1, "incl", "+plane", "#angle"),
    ("*", "angle", "+plane", "+plane", "#angle"),
    ("*", "dr_xy", "+plane", "+plane", "#dir"),
    ("*", "dr_xz", "+plane", "+plane", "#dir"),
))


def problem(data: PlaneSetData, cls: str, **settings) -> Problem:
    """One-vs-rest problem for ``cls``: its examples positive, all others negative."""
    from objcat.ilp.settings import Settings
    modes = [Mode.of(1, cls, "+planeset", head=True), *MODES]
    pos = [Struct(cls, (s,)) for c, s in data.examples if c == cls]
    neg = [Struct(cls, (s,)) for c, s in data.examples if c != cls]
    return Problem(data.facts, pos, neg, modes, Settings().with_("synthetic", **settings))


def write_files(data: PlaneSetData, cls: str, stem, **settings) -> None:
    """ALEPH's three files for ``cls`` (to run ALEPH itself, or ``objcat learn``, on them)."""
    from pathlib import Path

    from objcat.io.atomic import atomic_write_text
    from objcat.prolog import format_directive, format_term
    stem = Path(stem)
    head = Mode.of(1, cls, "+planeset", head=True)
    goals = [Struct("op", (500, "fy", "#")), head.term(), *(m.term() for m in MODES)]
    goals += [Struct("determination", (Struct("/", head.key), Struct("/", m.key)))
              for m in MODES]
    goals += [Struct("set", (k, v)) for k, v in settings.items()]
    lines = [format_directive(g) for g in goals]
    lines += ["n_of_parts(S, N) :- length(S, N)."]
    lines += [format_term(f) + "." for f in sorted(data.facts, key=lambda f: f.functor)]
    atomic_write_text(stem.with_suffix(".b"), "\n".join(lines) + "\n")
    for suffix, keep in ((".f", True), (".n", False)):
        atomic_write_text(stem.with_suffix(suffix), "".join(
            f"{cls}({format_term(s)}).\n" for c, s in data.examples if (c == cls) == keep))
