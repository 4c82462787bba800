"""Procedural objects: real-world sizes, wide variation, named parts, object frame."""

from __future__ import annotations

import numpy as np
import pytest

from objcat.errors import InputError
from objcat.scenes.objects import class_size_ranges, classes_of, make_object
from objcat.scenes.shapes import triangulate_polygon

ARENA = {"staircase", "step", "spiral_staircase", "wall", "wall_corner", "box", "pitch_ramp",
         "roll_ramp", "floor"}
HOME = {"table", "dining_chair", "office_chair", "armchair", "mug", "cup", "bowl", "plate",
        "bottle", "can", "cereal_box", "ball", "small_box", "tea_box", "carton"}


def test_every_class_of_the_issue_is_registered():
    assert set(classes_of("arena")) == ARENA
    assert set(classes_of("home")) == HOME
    assert set(class_size_ranges()) == ARENA | HOME
    with pytest.raises(InputError, match="unknown object class 'sofa'"):
        make_object("sofa", np.random.default_rng(0))


@pytest.mark.parametrize("name", sorted(ARENA | HOME))
def test_sizes_fall_in_the_class_range_and_vary_widely(name):
    rng = np.random.default_rng(42)
    table = class_size_ranges()[name]
    lo, hi = np.array(table["min"]), np.array(table["max"])
    objects = [make_object(name, rng) for _ in range(60)]
    sizes = np.array([o.size for o in objects])
    assert (sizes >= lo - 1e-9).all() and (sizes <= hi + 1e-9).all()
    span = hi - lo
    varied = span > 0
    covered = (sizes.max(axis=0) - sizes.min(axis=0))[varied] / span[varied]
    assert (covered > 0.4).all(), f"{name} sizes cover only {covered} of the range"
    for obj in objects[:5]:
        vlo, vhi = obj.mesh.bounds
        assert vlo[2] == pytest.approx(0.0, abs=1e-12)  # base on z = 0
        np.testing.assert_allclose((vlo[:2] + vhi[:2]) / 2, 0.0, atol=1e-12)
        np.testing.assert_allclose(obj.size, vhi - vlo)
        used = np.unique(obj.mesh.face_parts)
        assert len(used) == len(obj.mesh.part_names)  # every named part has faces
        assert obj.class_name == name


def test_staircase_parts_follow_the_steps():
    rng = np.random.default_rng(3)
    for _ in range(10):
        obj = make_object("staircase", rng)
        n = obj.params["steps"]
        assert 2 <= n <= 7
        names = obj.mesh.part_names
        assert names[:2 * n] == tuple(p for i in range(n)
                                      for p in (f"step{i}_riser", f"step{i}_tread"))
        assert obj.size[2] == pytest.approx(n * obj.params["rise"])
        assert obj.size[0] == pytest.approx(n * obj.params["run"])
        # each tread is horizontal at the height of its step
        mesh = obj.mesh
        for i in range(n):
            faces = mesh.faces[mesh.face_parts == names.index(f"step{i}_tread")]
            z = mesh.vertices[faces][..., 2]
            np.testing.assert_allclose(z, (i + 1) * obj.params["rise"])


def test_ramps_are_fifteen_degrees():
    rng = np.random.default_rng(5)
    for name, part in (("pitch_ramp", "slope"), ("roll_ramp", "panel0_slope")):
        mesh = make_object(name, rng).mesh
        faces = mesh.faces[mesh.face_parts == mesh.part_names.index(part)]
        tri = mesh.vertices[faces[0]]
        normal = np.cross(tri[1] - tri[0], tri[2] - tri[0])
        angle = np.degrees(np.arccos(abs(normal[2]) / np.linalg.norm(normal)))
        assert angle == pytest.approx(15.0)


def test_ear_clipping_covers_a_concave_polygon():
    poly = np.array([(0, 0), (0, 1), (1, 1), (1, 2), (2, 2), (2, 0)], dtype=float)
    tris = triangulate_polygon(poly)
    area = sum(abs(np.cross(poly[b] - poly[a], poly[c] - poly[a])) / 2 for a, b, c in tris)
    assert len(tris) == 4 and area == pytest.approx(3.0)


def test_generation_is_seeded():
    a = make_object("office_chair", np.random.default_rng(9))
    b = make_object("office_chair", np.random.default_rng(9))
    np.testing.assert_array_equal(a.mesh.vertices, b.mesh.vertices)
    assert a.params == b.params


@pytest.mark.parametrize("name", ["staircase", "step", "wall", "box", "pitch_ramp",
                                  "roll_ramp"])
def test_nist_elements_keep_their_standard_sizes_and_vary(name):
    from objcat.scenes.nist import NIST_CLASSES

    rng = np.random.default_rng(8)
    element = NIST_CLASSES[name]
    objects = [make_object(name, rng, "nist") for _ in range(40)]
    sizes = np.array([o.size for o in objects])
    assert (sizes >= np.array(element.size_min) - 1e-9).all()
    assert (sizes <= np.array(element.size_max) + 1e-9).all()
    assert len({tuple(s.round(3)) for s in sizes}) >= 5  # at least 5 distinct instances
    assert all(o.class_name == name for o in objects)


def test_nist_stairs_are_about_45_degrees_and_steps_span_a_lane():
    rng = np.random.default_rng(9)
    for _ in range(20):
        stairs = make_object("staircase", rng, "nist").params
        assert 0.18 <= stairs["rise"] <= 0.23
        assert 40 <= np.degrees(np.arctan2(stairs["rise"], stairs["run"])) <= 50.1
        assert 1.15 <= make_object("step", rng, "nist").params["width"] <= 1.25
        box = make_object("box", rng, "nist").size
        assert box.max() <= 2 * box.min()
    with pytest.raises(InputError, match="catalogue"):
        make_object("step", rng, "ikea")
