"""Every bin, tolerance and threshold of the relational description, in one frozen value.

Defaults are the PLOCRL paper's values (Farid & Sammut 2014) where the paper gives them:
extent and convex-hull ratios binned at 1, 1.5, ..., 10.5 with +-0.25, clamped at 10.5,
ratios below 1 written as the negative of their inverse; angles between normals binned
around fixed centres with +-15 degrees. Where the paper is silent the choice is ours and
is marked "(ours)" below and in docs/relational.md.

Coordinates are the sensor's optical frame (x right, y down, z forward, metres), or with
``frame="gravity"`` the same axes with the sensor's pitch and roll undone
(:mod:`objcat.relational.frame`).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields

from objcat.errors import InputError, check_positive


def _grid(start: float, stop: float, step: float) -> tuple[float, ...]:
    n = int(round((stop - start) / step))
    return tuple(round(start + i * step, 6) for i in range(n + 1))


GRIDS = {
    "30": {"theta_centres": _grid(-150.0, 180.0, 30.0), "phi_centres": _grid(0.0, 180.0, 30.0),
           "angle_centres": _grid(0.0, 180.0, 30.0)},
    "22.5": {"theta_centres": _grid(-157.5, 180.0, 22.5),
             "phi_centres": _grid(0.0, 180.0, 22.5), "angle_centres": _grid(0.0, 180.0, 22.5)},
}
"""Bin grids of normals and angles (DescriptionParams changes, each with +-15 degrees):
``30``, centres every 30 degrees (ours); ``22.5``, every 22.5 degrees, the grid the
paper's rules come from (its bins 45, 112, 135 and -135)."""
SIZE_GRID = {"size_centres": _grid(0.25, 3.0, 0.25), "size_tolerance": 0.125}
"""(ours) Bins of ``size/2`` for arena objects: convex hull diameters 0.25-3 m every
0.25 m (+-0.125, no gaps; smaller and larger take the outermost bins). A NIST step's
tread (1.2 m lane, 0.6-1.2 m deep) and a crate's top (0.25-0.7 m sides) share every
ratio and normal bin of the paper's language and differ in this one; each class still
spans several bins (docs/experiments.md, issue 19's decomposition)."""
TOP_VIEWS = ("ours", "paper")
FRAMES = ("sensor", "gravity")


@dataclass(frozen=True)
class DescriptionParams:
    """Parameters of :func:`objcat.relational.describe.describe`.

    ratio_centres, ratio_tolerance:
        bin centres and half-width for ratio_xy/ratio_yz/ratio_xz and ch_ratio (paper:
        1, 1.5, ..., 10.5, +-0.25). A ratio below 1 is replaced by minus its inverse
        before binning; values above the last centre take the last bin (clamped).
        Ties between two centres go to the centre of smaller magnitude.
    min_extent:
        (ours) extents below this many metres count as this value, so a perfectly flat
        wall (dz = 0) has a finite ratio that clamps to 10.5 instead of dividing by zero.
    theta_centres, phi_centres, normal_tolerance:
        (ours) bins of the normal in spherical coordinates of the optical frame,
        theta = atan2(ny, nx) in (-180, 180] (azimuth around the optical axis z, 0 when
        nx = ny = 0, i.e. for a plane facing the sensor) and phi = arccos(nz) in [0, 180]
        (inclination from +z; normals face the sensor, so visible planes have phi > 90).
        Centres every 30 degrees with +-15, so every direction has exactly one bin;
        theta wraps around (-180 is written as 180).
    polar_cap_deg:
        (ours) theta is written as 0 when the normal lies within this many degrees of the
        z axis. The azimuth of a normal along the optical axis is undefined (the paper:
        theta 0), and near it a millimetre of noise swings theta through every bin, so
        the whole polar phi bin (default: the same 15 degrees) shares theta 0.
    angle_centres, angle_tolerance:
        bins of the angle between two normals, 0-180 degrees (paper: fixed centres,
        +-15). The centres 0, 30, ..., 180 are ours; an angle farther than the
        tolerance from every centre gets no angle fact.
    size_centres, size_tolerance:
        (ours, not in the paper) bins of ``size(P, B)``, the plane's convex hull diameter
        in metres (values beyond the outermost centres take them). Empty (the default):
        no size facts, the paper's language, which has no absolute scale.
    adjacency_gap:
        (ours) two planes are adjacent, and get dr_xy/dr_xz facts, when their 3-D
        axis-aligned bounding boxes come within this many metres of each other on
        every axis.
    dr_tolerance:
        (ours) slack in metres of the bounding-rectangle comparisons behind the
        directional relations (how far a rectangle may overlap its neighbour's edge and
        still be north of it, how far apart two rectangles may be and still touch).
    frame:
        ``sensor`` (the paper's): normals and extents in the optical frame; ``gravity``:
        the same axes with pitch and roll undone, y straight down (up from the cloud's
        sensor pose, else from the floor plane; :mod:`objcat.relational.frame`).
    top_view:
        axes of the top view ``dr_xz``: ``ours``, east = +x and north = +z (away from
        the sensor); ``paper``, the paper's, north = +x and east = +z, so that printed
        rules read like the paper's (the relations are the same up to renaming).
    """

    ratio_centres: tuple[float, ...] = _grid(1.0, 10.5, 0.5)
    ratio_tolerance: float = 0.25
    min_extent: float = 0.001
    theta_centres: tuple[float, ...] = _grid(-150.0, 180.0, 30.0)
    phi_centres: tuple[float, ...] = _grid(0.0, 180.0, 30.0)
    normal_tolerance: float = 15.0
    polar_cap_deg: float = 15.0
    angle_centres: tuple[float, ...] = _grid(0.0, 180.0, 30.0)
    angle_tolerance: float = 15.0
    size_centres: tuple[float, ...] = ()
    size_tolerance: float = 0.25
    adjacency_gap: float = 0.05
    dr_tolerance: float = 0.02
    frame: str = "sensor"
    top_view: str = "ours"

    def __post_init__(self) -> None:
        for name, allowed in (("frame", FRAMES), ("top_view", TOP_VIEWS)):
            if getattr(self, name) not in allowed:
                raise InputError(name, f"must be one of {', '.join(allowed)}, got "
                                 f"{getattr(self, name)!r}")
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, str):
                continue
            if isinstance(value, tuple):
                if f.name == "size_centres" and not value:
                    continue  # optional predicate, off
                if not value or list(value) != sorted(set(value)):
                    raise InputError(f.name, "must be a non-empty increasing list of centres")
                object.__setattr__(self, f.name, tuple(float(v) for v in value))
            else:
                check_positive(f.name, value)
        if self.ratio_centres[0] < 1:
            raise InputError("ratio_centres", "ratio bins start at 1 (smaller ratios are "
                             "written as the negative inverse)")

    def to_dict(self) -> dict:
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}

    @classmethod
    def from_dict(cls, data: dict, source: str = "description parameters") -> DescriptionParams:
        known = {f.name for f in fields(cls)}
        unknown = set(data) - known
        if unknown:
            raise InputError(source, f"unknown description parameter(s) {sorted(unknown)}")
        try:
            return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in data.items()})
        except TypeError as exc:
            raise InputError(source, f"bad description parameters ({exc})") from None
        except InputError as exc:
            raise InputError(source, str(exc)) from None
