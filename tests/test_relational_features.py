"""Plane attributes and pairwise relations pinned on hand-made planes."""

from __future__ import annotations

import numpy as np
import pytest
from relational_helpers import box_faces, plane, rectangle, wall

from objcat.errors import InputError
from objcat.relational.binning import bin_label, nearest_bin, ratio_bins, signed_ratio
from objcat.relational.describe import describe
from objcat.relational.facts import Fact
from objcat.relational.params import DescriptionParams

P = DescriptionParams()


def attributes(facts, pid):
    return {f.pred: f.args[1] for f in facts if f.arity == 2 and f.args[0] == pid}


def relations(facts, pred, a, b):
    return {f.args[2] for f in facts.get(pred, a, b, None)}


def test_wall_two_by_one_metres():
    facts = describe([wall()])
    assert Fact("plane", ("pl00_1",)) in facts
    assert attributes(facts, "pl00_1") == {
        "distributed_along": "axisX",
        "ratio_xy": "2+-0.25",          # dx / dy = 2 / 1
        "ratio_yz": "10.5+-0.25",       # dy / dz with dz = 0: clamped at 10.5
        "ratio_xz": "10.5+-0.25",
        "ch_ratio": "2+-0.25",          # hull diameter sqrt(5) = 2.24 over width 1
        "normal_spherical_theta": "0+-15",   # normal along -z: azimuth undefined -> 0
        "normal_spherical_phi": "180+-15",
    }


def test_upright_wall_has_negative_inverse_ratio():
    tall = plane(rectangle((0.0, 0.5), (-1.0, 1.0), 2.0), 4, scene=7)
    attrs = attributes(describe([tall]), "pl07_4")
    assert attrs["distributed_along"] == "axisY"
    assert attrs["ratio_xy"] == "-4+-0.25"  # dx / dy = 0.25 -> -(1 / 0.25)
    assert attrs["ch_ratio"] == "4+-0.25"   # diameter 2.06 / width 0.5 = 4.12


def test_ratio_binning_follows_the_paper():
    ratios = signed_ratio([1.0, 1.2, 1.3, 3.0, 40.0, 0.9, 1 / 1.6, 0.01],
                          [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0], P.min_extent)
    assert ratio_bins(ratios, P.ratio_centres, P.ratio_tolerance) == [
        "1+-0.25", "1+-0.25", "1.5+-0.25", "3+-0.25", "10.5+-0.25", "-1+-0.25",
        "-1.5+-0.25", "-10.5+-0.25"]
    assert P.ratio_centres[0] == 1.0 and P.ratio_centres[-1] == 10.5
    assert len(P.ratio_centres) == 20


def test_bins_with_gaps_and_wrapping():
    centres = (0.0, 45.0, 90.0)
    assert nearest_bin(np.array([10.0, 29.0, 30.0, 50.0, 120.0]), centres, 15.0).tolist() == \
        [0, -1, 1, 1, -1]
    # Azimuths wrap: -172 degrees is 8 degrees from 180.
    assert nearest_bin(np.array([-172.0, 172.0]), P.theta_centres, 15.0,
                       period=360.0).tolist() == [len(P.theta_centres) - 1] * 2
    assert bin_label(-1.5, 0.25) == "-1.5+-0.25" and bin_label(90, 15) == "90+-15"


def test_box_faces_spherical_normals():
    facts = describe(box_faces())
    top, front, side = "pl00_1", "pl00_2", "pl00_3"
    assert attributes(facts, top)["normal_spherical_theta"] == "-90+-15"  # normal -y (up)
    assert attributes(facts, top)["normal_spherical_phi"] == "90+-15"
    assert attributes(facts, front)["normal_spherical_phi"] == "180+-15"  # normal -z
    assert attributes(facts, side)["normal_spherical_theta"] == "180+-15"  # normal -x
    assert attributes(facts, top)["distributed_along"] == "axisZ"


def test_box_faces_are_mutually_perpendicular():
    facts = describe(box_faces())
    ids = ["pl00_1", "pl00_2", "pl00_3"]
    for a in ids:
        for b in ids:
            if a != b:
                assert relations(facts, "angle", a, b) == {"90+-15"}
    assert len(facts.get("angle")) == 6


def test_box_faces_directional_relations():
    facts = describe(box_faces())
    top, front, side = "pl00_1", "pl00_2", "pl00_3"
    # Front view (x right = east, -y up = north): the top face is a line on the front
    # face's upper edge, the side face a line on its left edge.
    assert relations(facts, "dr_xy", top, front) == {"north", "is_covered"}
    assert relations(facts, "dr_xy", front, top) == {"south", "covers"}
    assert relations(facts, "dr_xy", side, front) == {"west", "is_covered"}
    assert relations(facts, "dr_xy", top, side) == {"north", "east", "connected"}
    # Top view (x right = east, z forward = north): the front face is the top face's
    # near edge, the side face its left edge.
    assert relations(facts, "dr_xz", front, top) == {"south", "is_covered"}
    assert relations(facts, "dr_xz", side, top) == {"west", "is_covered"}
    assert relations(facts, "dr_xz", front, side) == {"south", "east", "connected"}
    assert relations(facts, "dr_xz", top, front) == {"north", "covers"}


def test_directional_relations_only_for_adjacent_planes():
    far = plane(rectangle((3.0, 3.5), (0.0, 0.5), 2.0), 9)
    facts = describe(box_faces() + [far])
    assert not [f for f in facts if f.pred.startswith("dr_") and "pl00_9" in f.args]
    assert relations(facts, "angle", "pl00_9", "pl00_2") == {"0+-15"}  # both face -z


def test_staircase_steps_stack_north_in_both_views():
    riser1 = plane(rectangle((0.0, 0.8), (0.3, 0.5), 2.0), 1)
    tread1 = plane(rectangle((0.0, 0.8), 0.3, (2.0, 2.3)), 2)
    riser2 = plane(rectangle((0.0, 0.8), (0.1, 0.3), 2.3), 3)
    facts = describe([riser1, tread1, riser2])
    for view in ("dr_xy", "dr_xz"):  # up the stairs is north in front and top view
        assert "north" in relations(facts, view, "pl00_2", "pl00_1")
        assert "north" in relations(facts, view, "pl00_3", "pl00_2")
        assert "south" in relations(facts, view, "pl00_1", "pl00_2")
    assert relations(facts, "angle", "pl00_1", "pl00_3") == {"0+-15"}
    assert relations(facts, "angle", "pl00_1", "pl00_2") == {"90+-15"}
    # The risers are 0.3 m apart in depth: not adjacent, so no directional relation.
    assert not relations(facts, "dr_xy", "pl00_3", "pl00_1")


def test_noisy_planes_keep_their_bins():
    rng = np.random.default_rng(3)
    faces = box_faces()
    noisy = [plane(rectangle(*spec) + rng.normal(0, 0.002, (441, 3)), i + 1, first=1000 * i)
             for i, spec in enumerate([((0.1, 0.4), 0.2, (1.0, 1.4)),
                                       ((0.1, 0.4), (0.2, 0.4), 1.0),
                                       (0.1, (0.2, 0.4), (1.0, 1.4))])]
    clean, rough = describe(faces), describe(noisy)
    for pred in ("angle", "normal_spherical_theta", "normal_spherical_phi",
                 "distributed_along"):
        assert set(clean.get(pred)) == set(rough.get(pred)), pred


def test_parameters_change_the_bins_and_are_validated():
    coarse = DescriptionParams(angle_centres=(0.0, 90.0, 180.0), angle_tolerance=45.0)
    facts = describe(box_faces(), coarse)
    assert relations(facts, "angle", "pl00_1", "pl00_2") == {"90+-45"}
    with pytest.raises(InputError, match="angle_tolerance"):
        DescriptionParams(angle_tolerance=0)
    with pytest.raises(InputError, match="increasing"):
        DescriptionParams(angle_centres=(90.0, 0.0))
    assert DescriptionParams.from_dict(coarse.to_dict()) == coarse
    with pytest.raises(InputError, match="unknown"):
        DescriptionParams.from_dict({"bogus": 1})


def test_empty_and_single_scene():
    assert len(describe([])) == 0
    assert not describe([wall()]).get("angle")


def test_size_facts_only_when_size_bins_are_given():
    # the 2 x 1 m wall: hull diameter sqrt(5) = 2.24 m -> the 2.25 bin, and 0.8 clamps
    assert "size" not in attributes(describe([wall()]), "pl00_1")  # the paper's language
    sized = DescriptionParams(size_centres=(0.25, 0.75, 1.25, 1.75, 2.25), size_tolerance=0.25)
    assert attributes(describe([wall()], sized), "pl00_1")["size"] == "2.25+-0.25"
    small = DescriptionParams(size_centres=(0.25, 0.75), size_tolerance=0.25)
    assert attributes(describe([wall()], small), "pl00_1")["size"] == "0.75+-0.25"
