"""The standard elements of the NIST rescue arenas, the objects of the PLOCRL paper.

Farid & Sammut (2014) scanned the elements of a RoboCup Rescue / NIST arena. Those arenas
are built on a grid of 1.2 m (4 ft) lanes from plywood/OSB panels (4 x 8 ft sheets), so
their elements come in few, standard sizes; the ranges below are those of the arena
standard as summarised in issue 19 (NIST standard test methods for response robots):

========== ================================================================= ==========
element    dimensions drawn (uniform, metres / degrees)                      source
========== ================================================================= ==========
staircase  2-7 steps, slope 40-50 degrees (about 45), riser 0.18-0.23,       arena
           run = riser / tan(slope), width 0.9-1.2 (a lane), closed sides    standard
step       a single step 0.10-0.30 high spanning the 1.2 m lane              arena
           (width 1.15-1.25), 0.6-1.2 deep (the platform it leads onto;      standard;
           the depth is ours)                                                depth ours
wall       plywood panels 1.22 m wide, one or two side by side, 1.22 or      4 x 8 ft
           2.44 m high (upright or on its side), 0.02-0.10 thick (sheet and  sheets
           frame)
box        boxes and crates, every side 0.25-0.70, no side more than twice   (ours:
           another (a crate, not a board or a step)                          crates)
ramps      15 degree pitch and roll ramps, as :mod:`objcat.scenes.arena`,    arena
           one lane (1.2 m) wide, 1.2-2.4 long                               standard
========== ================================================================= ==========

Variation stays: every draw is continuous (or a choice of standard panel counts), so no
two instances are alike, and the scenes add distance, bearing, yaw, partial views and
occlusion. The generators are not registered classes: :func:`objcat.scenes.objects.
make_object` takes ``catalogue="nist"`` and then builds these instead of the wider
:mod:`objcat.scenes.arena` ranges, under the same class names; spiral staircases and
floors are not arena standard elements and stay as they are.
"""

from __future__ import annotations

import math

import numpy as np

from objcat.geometry.mesh import Mesh
from objcat.scenes.arena import FACES, RAMP_DEG, roll_ramp, stair_profile
from objcat.scenes.registry import ObjectClass, draw
from objcat.scenes.shapes import box, prism

PANEL = 1.22
"""A 4 ft plywood sheet's width (metres); sheets are 8 ft = 2.44 m long."""
_TAN = math.tan(math.radians(RAMP_DEG))


def nist_staircase(rng: np.random.Generator) -> tuple[Mesh, dict]:
    """A straight flight of 2-7 steps at about 45 degrees, one lane wide, closed sides."""
    steps = int(rng.integers(2, 8))
    rise, slope = draw(rng, 0.18, 0.23), draw(rng, 40.0, 50.0)
    run = round(rise / math.tan(math.radians(slope)), 3)
    width = draw(rng, 0.9, 1.2)
    profile, names = stair_profile(steps, rise, run)
    mesh = prism(profile, -width / 2, width / 2, names, ("side_right", "side_left"), "xzy")
    return mesh, {"steps": steps, "rise": rise, "run": run, "slope_deg": slope,
                  "width": width}


def nist_step(rng: np.random.Generator) -> tuple[Mesh, dict]:
    """A single step across a 1.2 m lane: riser in front, the platform's top behind it."""
    rise, depth, width = draw(rng, 0.10, 0.30), draw(rng, 0.6, 1.2), draw(rng, 1.15, 1.25)
    names = FACES | {"front": "riser", "top": "tread", "left": "side_left",
                     "right": "side_right"}
    return box((0, 0, 0), (depth, width, rise), names), {
        "rise": rise, "depth": depth, "width": width}


def nist_wall(rng: np.random.Generator) -> tuple[Mesh, dict]:
    """One or two plywood panels side by side, 1.22 or 2.44 m high, face towards -x."""
    panels = int(rng.integers(1, 3))
    height = PANEL * int(rng.integers(1, 3))
    thickness = draw(rng, 0.02, 0.10)
    names = {"front": "front", "back": "back", "top": "top", "*": "edges"}
    return box((0, 0, 0), (thickness, panels * PANEL, height), names), {
        "thickness": thickness, "panels": panels, "length": panels * PANEL, "height": height}


def nist_box(rng: np.random.Generator) -> tuple[Mesh, dict]:
    """A box or crate: sides 0.25-0.70 m, none more than twice another."""
    while True:
        size = [draw(rng, 0.25, 0.70) for _ in range(3)]
        if max(size) <= 2 * min(size):
            break
    return box((0, 0, 0), size, FACES), dict(zip("xyz", size, strict=True))


def nist_pitch_ramp(rng: np.random.Generator) -> tuple[Mesh, dict]:
    """A 15 degree ramp one lane wide rising away from the robot (along +x)."""
    length, width = draw(rng, 1.2, 2.4), draw(rng, 1.15, 1.25)
    height = length * _TAN
    profile = np.array([(0.0, 0.0), (length, height), (length, 0.0)])
    mesh = prism(profile, -width / 2, width / 2, ["slope", "back", "bottom"],
                 ("side_right", "side_left"), "xzy")
    return mesh, {"length": length, "width": width, "angle_deg": RAMP_DEG}


def nist_roll_ramp(rng: np.random.Generator) -> tuple[Mesh, dict]:
    """The arena's roll ramps (:func:`objcat.scenes.arena.roll_ramp`: 15 degree panels)."""
    return roll_ramp(rng)


NIST_CLASSES = {
    "staircase": ObjectClass("staircase", "arena", nist_staircase, (0.30, 0.9, 0.36),
                             (1.93, 1.2, 1.61)),
    "step": ObjectClass("step", "arena", nist_step, (0.6, 1.15, 0.10), (1.2, 1.25, 0.30)),
    "wall": ObjectClass("wall", "arena", nist_wall, (0.02, PANEL, PANEL),
                        (0.10, 2 * PANEL, 2 * PANEL)),
    "box": ObjectClass("box", "arena", nist_box, (0.25, 0.25, 0.25), (0.7, 0.7, 0.7)),
    "pitch_ramp": ObjectClass("pitch_ramp", "arena", nist_pitch_ramp,
                              (1.2, 1.15, 1.2 * _TAN), (2.4, 1.25, 2.4 * _TAN)),
    "roll_ramp": ObjectClass("roll_ramp", "arena", nist_roll_ramp,
                             (0.6, 0.6, 0.6 * _TAN), (4.8, 1.2, 1.2 * _TAN)),
}
"""Class name -> the NIST element generator used for it with ``catalogue="nist"``."""

CATALOGUES = ("random", "nist")
"""``random``: :mod:`objcat.scenes.arena`'s wide ranges; ``nist``: the table above."""
