"""Household objects: furniture and the tabletop things of the mOSD scenes.

Sizes are those of real products (furniture standards: table height 60-80 cm, seat height
38-55 cm; tableware: mugs 7-10 cm across, plates 18-30 cm, soda and food cans 5.2-10 cm
across, cereal boxes 19-32 cm wide, balls from tennis ball to football). Object frame and
part naming as in :mod:`objcat.scenes.shapes` (z up, front faces -x).
"""

from __future__ import annotations

import math

import numpy as np

from objcat.geometry.mesh import Mesh
from objcat.scenes.registry import draw, object_class
from objcat.scenes.shapes import box, combine, lathe, rotation_z, translation, tube

_BOX_FACES = {f: f for f in ("front", "back", "left", "right", "top", "bottom")}


def _legs(x0: float, x1: float, y0: float, y1: float, side: float, height: float,
          name: str = "leg") -> list[Mesh]:
    """Four square legs of ``side`` standing inside the rectangle [x0, x1] x [y0, y1]."""
    return [box((x, y, 0), (x + side, y + side, height), f"{name}{i}")
            for i, (x, y) in enumerate([(x0, y0), (x1 - side, y0), (x1 - side, y1 - side),
                                        (x0, y1 - side)])]


def _slab(lo, hi, top: str = "top", rest: str = "top_edge") -> Mesh:
    return box(lo, hi, {"top": top, "*": rest})


@object_class("table", "home", (0.5, 0.6, 0.6), (1.2, 1.8, 0.8))
def table(rng: np.random.Generator) -> tuple[Mesh, dict]:
    """A rectangular four-legged table, or a round pedestal table (one in three)."""
    height, thick = draw(rng, 0.6, 0.8), draw(rng, 0.02, 0.05)
    if rng.random() < 1 / 3:
        radius = draw(rng, 0.3, 0.6)
        profile = [(0, height - thick), (radius, height - thick), (radius, height),
                   (0, height)]
        foot = draw(rng, 0.2, 0.8) * radius
        mesh = combine([
            lathe(profile, ["top_edge", "top_edge", "top"], 48),
            lathe([(0.035, 0.02), (0.035, height - thick)], ["leg0"], 16),
            lathe([(0, 0), (foot, 0), (foot, 0.02), (0, 0.02)], ["foot"] * 3, 32),
        ])
        return mesh, {"shape": "round", "height": height, "thickness": thick,
                      "radius": radius, "foot_radius": foot}
    depth, length = draw(rng, 0.5, 1.0), draw(rng, 0.6, 1.8)
    leg, inset = draw(rng, 0.03, 0.07), draw(rng, 0.0, 0.08)
    mesh = combine([_slab((0, 0, height - thick), (depth, length, height))]
                   + _legs(inset, depth - inset, inset, length - inset, leg, height - thick))
    return mesh, {"shape": "rectangular", "height": height, "thickness": thick,
                  "depth": depth, "length": length, "leg": leg, "inset": inset}


@object_class("dining_chair", "home", (0.38, 0.38, 0.77), (0.5, 0.5, 1.03))
def dining_chair(rng: np.random.Generator) -> tuple[Mesh, dict]:
    """Four legs, a seat, and a backrest at the back (+x): a solid panel or two posts with
    a top rail."""
    depth, width = draw(rng, 0.38, 0.5), draw(rng, 0.38, 0.5)
    seat_h, seat_t = draw(rng, 0.42, 0.48), draw(rng, 0.02, 0.06)
    leg, back_h, back_t = draw(rng, 0.025, 0.045), draw(rng, 0.35, 0.55), draw(rng, 0.02, 0.04)
    panel = bool(rng.integers(2))
    top = seat_h + back_h
    parts = [_slab((0, 0, seat_h - seat_t), (depth, width, seat_h), "seat", "seat_edge")]
    parts += _legs(0, depth, 0, width, leg, seat_h - seat_t)
    if panel:
        parts.append(box((depth - back_t, 0, seat_h), (depth, width, top), "backrest"))
    else:
        rail = draw(rng, 0.06, 0.15)
        parts += [box((depth - back_t, y, seat_h), (depth, y + leg, top - rail), "backrest")
                  for y in (0, width - leg)]
        parts.append(box((depth - back_t, 0, top - rail), (depth, width, top), "backrest"))
    return combine(parts), {"depth": depth, "width": width, "seat_height": seat_h,
                            "back_height": back_h, "back": "panel" if panel else "posts"}


@object_class("office_chair", "home", (0.55, 0.52, 0.85), (0.8, 0.72, 1.35))
def office_chair(rng: np.random.Generator) -> tuple[Mesh, dict]:
    """A five-star base, a gas column, a seat and a reclined backrest; arms on half."""
    reach, seat_h = draw(rng, 0.28, 0.35), draw(rng, 0.42, 0.55)
    depth, width, seat_t = draw(rng, 0.42, 0.5), draw(rng, 0.45, 0.52), draw(rng, 0.06, 0.1)
    back_h, back_t, gap = draw(rng, 0.4, 0.65), draw(rng, 0.05, 0.08), draw(rng, 0.05, 0.12)
    recline = draw(rng, 5.0, 15.0)
    arms = bool(rng.integers(2))
    spoke = box((0, -0.025, 0.02), (reach, 0.025, 0.07), "base")
    parts = [spoke.transformed(rotation_z(math.radians(90 + 72 * k))) for k in range(5)]
    parts.append(lathe([(0.028, 0.07), (0.028, seat_h - seat_t)], ["column"], 16))
    seat = _slab((-depth / 2, -width / 2, seat_h - seat_t), (depth / 2, width / 2, seat_h),
                 "seat", "seat_edge")
    back = box((0, -0.45 * width, 0), (back_t, 0.45 * width, back_h), "backrest")
    pivot = translation((depth / 2 - back_t, 0, seat_h + gap))
    tilt = np.eye(4)
    tilt[:3, :3] = _rotation_y(math.radians(recline))
    parts += [seat, back.transformed(pivot @ tilt)]
    if arms:
        for y in (-width / 2, width / 2 - 0.05):
            parts.append(box((-depth / 3, y, seat_h + 0.18), (depth / 3, y + 0.05,
                                                                 seat_h + 0.22), "armrests"))
            parts.append(box((-0.02, y + 0.015, seat_h), (0.02, y + 0.035, seat_h + 0.18),
                             "armrests"))
    # five casters under the spokes' tips
    for k in range(5):
        a = math.radians(90 + 72 * k)
        parts.append(box((reach * math.cos(a) - 0.02, reach * math.sin(a) - 0.02, 0),
                         (reach * math.cos(a) + 0.02, reach * math.sin(a) + 0.02, 0.02),
                         "base"))
    return combine(parts), {"base_reach": reach, "seat_height": seat_h, "depth": depth,
                            "width": width, "back_height": back_h, "recline_deg": recline,
                            "arms": arms}


def _rotation_y(angle: float) -> np.ndarray:
    """Rotation about y by ``angle``: positive tips the +z end towards +x (reclines)."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


@object_class("armchair", "home", (0.7, 0.7, 0.75), (0.95, 1.0, 1.05))
def armchair(rng: np.random.Generator) -> tuple[Mesh, dict]:
    """An upholstered chair: a base block with a seat cushion, a thick back, two arms."""
    depth, width, height = draw(rng, 0.7, 0.95), draw(rng, 0.7, 1.0), draw(rng, 0.75, 1.05)
    seat_h, arm_h = draw(rng, 0.38, 0.46), draw(rng, 0.55, 0.7)
    arm_w, back_t = draw(rng, 0.1, 0.2), draw(rng, 0.15, 0.25)
    parts = [
        box((0, arm_w, 0), (depth - back_t, width - arm_w, seat_h), {"top": "seat",
                                                                     "*": "base"}),
        box((depth - back_t, 0, 0), (depth, width, height), "back"),
        box((0, 0, 0), (depth - back_t, arm_w, arm_h), "arm_right"),
        box((0, width - arm_w, 0), (depth - back_t, width, arm_h), "arm_left"),
    ]
    return combine(parts), {"depth": depth, "width": width, "height": height,
                            "seat_height": seat_h, "arm_height": arm_h}


def _handle(r_at, z0: float, z1: float, reach: float, radius: float) -> Mesh:
    """A C-shaped handle on the +y side from height z0 to z1, ``reach`` out from the wall
    (whose radius at height z is ``r_at(z)``)."""
    t = np.linspace(0.0, math.pi, 16)
    mid, half = (z0 + z1) / 2, (z1 - z0) / 2
    z = mid + half * np.cos(t)
    y = np.array([r_at(zi) for zi in z]) + reach * np.sin(t)
    path = np.column_stack([y, np.zeros_like(t), z])  # in the x-z plane, then turned to +y
    return tube(path, radius, "handle").transformed(rotation_z(math.pi / 2))


def _vessel(r_bottom: float, r_top: float, height: float, wall: float,
            segments: int = 32) -> Mesh:
    """A straight or tapered open vessel: bottom, outer wall, rim, inner wall, inner floor."""
    profile = [(0, 0), (r_bottom, 0), (r_top, height), (r_top - wall, height),
               (r_bottom - wall, wall), (0, wall)]
    return lathe(profile, ["bottom", "outer", "rim", "inner", "inner"], segments)


@object_class("mug", "home", (0.07, 0.09, 0.08), (0.1, 0.142, 0.12))
def mug(rng: np.random.Generator) -> tuple[Mesh, dict]:
    """A straight-walled mug with a handle."""
    radius, height, wall = draw(rng, 0.035, 0.05), draw(rng, 0.08, 0.12), draw(rng, 0.003,
                                                                               0.006)
    reach, grip = draw(rng, 0.02, 0.035), draw(rng, 0.004, 0.007)
    handle = _handle(lambda z: radius, 0.2 * height, 0.85 * height, reach, grip)
    return combine([_vessel(radius, radius, height, wall), handle]), {
        "radius": radius, "height": height, "wall": wall, "handle_reach": reach}


@object_class("cup", "home", (0.07, 0.07, 0.06), (0.1, 0.125, 0.11))
def cup(rng: np.random.Generator) -> tuple[Mesh, dict]:
    """A tapered cup (wider at the rim), with a small handle on half of them."""
    r_top, height = draw(rng, 0.035, 0.05), draw(rng, 0.06, 0.11)
    r_bottom, wall = draw(rng, 0.7, 0.9) * r_top, draw(rng, 0.002, 0.004)
    parts = [_vessel(r_bottom, r_top, height, wall)]
    has_handle = bool(rng.integers(2))
    if has_handle:
        reach = draw(rng, 0.012, 0.02)

        def radius_at(z: float) -> float:
            return r_bottom + (r_top - r_bottom) * z / height

        parts.append(_handle(radius_at, 0.35 * height, 0.85 * height, reach, 0.004))
    return combine(parts), {"top_radius": r_top, "bottom_radius": r_bottom,
                            "height": height, "handle": has_handle}


@object_class("bowl", "home", (0.12, 0.12, 0.04), (0.28, 0.28, 0.09))
def bowl(rng: np.random.Generator) -> tuple[Mesh, dict]:
    """A round bowl: quarter-ellipse wall from a flat foot to the rim."""
    radius, height = draw(rng, 0.06, 0.14), draw(rng, 0.04, 0.09)
    foot, wall = draw(rng, 0.4, 0.6) * radius, draw(rng, 0.003, 0.006)
    t = np.linspace(0.0, math.pi / 2, 9)
    outer = [(foot + (radius - foot) * math.sin(a), height * (1 - math.cos(a))) for a in t]
    inner = [(max(r - wall, 0.0), max(z, wall)) for r, z in outer[::-1]]
    profile = [(0.0, 0.0)] + outer + inner + [(0.0, wall)]
    names = ["foot"] + ["outer"] * 8 + ["rim"] + ["inner"] * 9
    return lathe(profile, names, 48), {"radius": radius, "height": height, "foot": foot}


@object_class("plate", "home", (0.18, 0.18, 0.015), (0.3, 0.3, 0.03))
def plate(rng: np.random.Generator) -> tuple[Mesh, dict]:
    """A dinner or side plate: a flat well and a sloping rim."""
    radius, height = draw(rng, 0.09, 0.15), draw(rng, 0.015, 0.03)
    well = draw(rng, 0.6, 0.75) * radius
    profile = [(0, 0), (0.8 * well, 0), (radius, height), (radius - 0.004, height),
               (well, 0.005), (0, 0.005)]
    return lathe(profile, ["bottom", "underside", "rim", "rim", "top"], 48), {
        "radius": radius, "height": height, "well_radius": well}


@object_class("bottle", "home", (0.06, 0.06, 0.18), (0.1, 0.1, 0.35))
def bottle(rng: np.random.Generator) -> tuple[Mesh, dict]:
    """A bottle: cylindrical body, rounded shoulder, neck and cap."""
    radius, height = draw(rng, 0.03, 0.05), draw(rng, 0.18, 0.35)
    neck_r, cap_h = draw(rng, 0.011, 0.016), draw(rng, 0.015, 0.025)
    shoulder, neck_len = draw(rng, 0.55, 0.75) * height, draw(rng, 0.04, 0.08)
    neck_z = height - cap_h - neck_len
    t = np.linspace(0.0, math.pi / 2, 6)[1:]
    curve = [(neck_r + (radius - neck_r) * math.cos(a), shoulder + (neck_z - shoulder)
              * math.sin(a)) for a in t]
    profile = ([(0, 0), (radius, 0), (radius, shoulder)] + curve
               + [(neck_r, height - cap_h), (neck_r + 0.002, height - cap_h),
                  (neck_r + 0.002, height), (0, height)])
    names = ["bottom", "body"] + ["shoulder"] * 5 + ["neck", "cap", "cap", "cap"]
    return lathe(profile, names, 32), {"radius": radius, "height": height,
                                       "neck_radius": neck_r, "shoulder": shoulder}


@object_class("can", "home", (0.052, 0.052, 0.07), (0.1, 0.1, 0.17))
def can(rng: np.random.Generator) -> tuple[Mesh, dict]:
    """A drink or food can with a recessed lid."""
    radius, height = draw(rng, 0.026, 0.05), draw(rng, 0.07, 0.17)
    profile = [(0, 0), (radius, 0), (radius, height), (radius - 0.004, height - 0.004),
               (0, height - 0.004)]
    return lathe(profile, ["bottom", "side", "top", "top"], 32), {
        "radius": radius, "height": height}


@object_class("cereal_box", "home", (0.05, 0.18, 0.25), (0.1, 0.32, 0.4))
def cereal_box(rng: np.random.Generator) -> tuple[Mesh, dict]:
    """A cereal box standing upright, its wide face to the front."""
    size = (draw(rng, 0.05, 0.1), draw(rng, 0.18, 0.32), draw(rng, 0.25, 0.4))
    return box((0, 0, 0), size, _BOX_FACES), dict(zip(("depth", "width", "height"), size,
                                                       strict=True))


@object_class("ball", "home", (0.06, 0.06, 0.06), (0.3, 0.3, 0.3))
def ball(rng: np.random.Generator) -> tuple[Mesh, dict]:
    """A ball, from a tennis ball to a football."""
    radius = draw(rng, 0.03, 0.15)
    t = np.linspace(0.0, math.pi, 17)
    profile = [(radius * math.sin(a), radius * (1 - math.cos(a))) for a in t]
    return lathe(profile, ["surface"] * 16, 32), {"radius": radius}


def _household_box(rng: np.random.Generator, lo: float, hi: float, thin: float
                   ) -> tuple[Mesh, dict]:
    """A closed box with sides drawn in [lo, hi] (the shortest at least ``thin``), standing
    on any of its faces: the longer horizontal side along y, as the class table reads."""
    sides = sorted([draw(rng, lo, hi), draw(rng, lo, hi), draw(rng, max(lo, thin), hi)])
    if rng.random() < 0.5:  # standing on its largest face or upright on a smaller one
        width, depth, height = sides[2], sides[1], sides[0]
    else:
        width, depth, height = sides[2], sides[0], sides[1]
    return box((0, 0, 0), (depth, width, height), _BOX_FACES), {
        "depth": depth, "width": width, "height": height}


@object_class("small_box", "home", (0.03, 0.03, 0.03), (0.15, 0.15, 0.15))
def small_box(rng: np.random.Generator) -> tuple[Mesh, dict]:
    """A small household box (matches, pills, jewellery, tea lights): 3-15 cm sides."""
    return _household_box(rng, 0.03, 0.15, 0.03)


@object_class("tea_box", "home", (0.05, 0.05, 0.05), (0.13, 0.22, 0.22))
def tea_box(rng: np.random.Generator) -> tuple[Mesh, dict]:
    """A tea, cracker or spice box: one long side of 10-22 cm, the others 5-13 cm."""
    length, a, b = draw(rng, 0.1, 0.22), draw(rng, 0.05, 0.13), draw(rng, 0.05, 0.13)
    upright = rng.random() < 0.5  # long side up, or lying on its side
    depth, other = min(a, b), max(a, b)
    if upright:
        width, height = other, length
        if width < depth:
            width, depth = depth, width
        return box((0, 0, 0), (depth, width, height), _BOX_FACES), {
            "depth": depth, "width": width, "height": height}
    return box((0, 0, 0), (other, length, depth), _BOX_FACES), {
        "depth": other, "width": length, "height": depth}


@object_class("carton", "home", (0.1, 0.15, 0.08), (0.3, 0.35, 0.3))
def carton(rng: np.random.Generator) -> tuple[Mesh, dict]:
    """A parcel, shoe or storage box: 15-35 cm long, 10-30 cm deep, 8-30 cm high."""
    length, depth, height = draw(rng, 0.15, 0.35), draw(rng, 0.1, 0.3), draw(rng, 0.08, 0.3)
    depth = min(depth, length)
    return box((0, 0, 0), (depth, length, height), _BOX_FACES), {
        "depth": depth, "width": length, "height": height}
