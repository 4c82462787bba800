"""The description's frame (sensor vs gravity), the paper's bin grid and top-view axes."""

from __future__ import annotations

import numpy as np
import pytest
from relational_helpers import plane, rectangle

from objcat.errors import InputError
from objcat.relational.describe import describe
from objcat.relational.frame import gravity_rotation, in_frame, up_from_floor, up_from_pose
from objcat.relational.params import GRIDS, DescriptionParams
from objcat.scenes.generate import camera_pose


def attributes(facts, pid):
    return {f.pred: f.args[1] for f in facts if f.arity == 2 and f.args[0] == pid}


def _seen(points_world: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """World points in the optical frame of a camera at ``pose``."""
    return (points_world - pose[:3, 3]) @ pose[:3, :3]


def _scene(pose: np.ndarray):
    """A 1.2 m wide, 1 m tall wall 3 m ahead (face towards the robot) and a floor patch,
    seen through ``pose``."""
    wall = rectangle(3.0, (-0.6, 0.6), (0.0, 1.0))
    floor = rectangle((1.0, 2.5), (-1.0, 1.0), 0.0)
    return [plane(_seen(wall, pose), 1), plane(_seen(floor, pose), 2, first=10000)]


def test_gravity_rotation_undoes_pitch_and_roll():
    pose = camera_pose(1.2, 45.0, 6.0)
    up = up_from_pose(pose)
    rotation = gravity_rotation(up)
    np.testing.assert_allclose(rotation @ up, [0, -1, 0], atol=1e-12)
    np.testing.assert_allclose(rotation @ rotation.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(rotation) == pytest.approx(1.0)
    assert up_from_pose(np.eye(4)) is None and up_from_pose(None) is None


@pytest.mark.parametrize("tilt", [20.0, 40.0, 60.0])
def test_a_wall_has_the_same_bins_at_every_pitch_in_the_gravity_frame(tilt):
    pose = camera_pose(1.0, tilt)
    planes = _scene(pose)
    gravity = DescriptionParams(frame="gravity")
    wall = attributes(describe(planes, gravity, pose), "pl00_1")
    assert wall["normal_spherical_phi"] == "180+-15"  # faces the sensor, horizontally
    assert wall["normal_spherical_theta"] == "0+-15"
    assert wall["ratio_xy"] == "1+-0.25"  # 1.2 m wide, 1 m tall: an upright face
    floor = attributes(describe(planes, gravity, pose), "pl00_2")
    assert floor["normal_spherical_phi"] == "90+-15"
    assert floor["normal_spherical_theta"] == "-90+-15"  # up is -y
    # in the sensor frame the wall's inclination follows the pitch
    sensor = attributes(describe(planes, DescriptionParams(), pose), "pl00_1")
    assert sensor["normal_spherical_phi"] == ("150+-15" if tilt < 45 else "120+-15")


def test_without_a_pose_the_floor_gives_up():
    pose = camera_pose(1.0, 35.0, -5.0)
    planes = _scene(pose)
    np.testing.assert_allclose(up_from_floor(planes), up_from_pose(pose), atol=1e-9)
    with_pose = describe(planes, DescriptionParams(frame="gravity"), pose)
    without = describe(planes, DescriptionParams(frame="gravity"))
    assert set(with_pose) == set(without)
    assert in_frame(planes, "sensor") == planes


def test_rotated_planes_keep_id_points_and_hull():
    pose = camera_pose(1.0, 30.0)
    planes = _scene(pose)
    turned = in_frame(planes, "gravity", pose)
    for a, b in zip(planes, turned, strict=True):
        assert a.id == b.id and a.hull_diameter == b.hull_diameter
        np.testing.assert_array_equal(a.indices, b.indices)
    # the wall's box in the gravity frame: 1.2 wide (x), 1 tall (y), flat in depth (z)
    np.testing.assert_allclose(turned[0].extent, [1.2, 1.0, 0.0], atol=1e-9)


def test_paper_grid_and_top_view():
    pose = camera_pose(1.0, 30.0)
    planes = _scene(pose)
    paper = DescriptionParams(frame="gravity", **GRIDS["22.5"])
    angles = {f.args[2] for f in describe(planes, paper, pose).get("angle")}
    assert angles == {"90+-15"}
    grid = DescriptionParams(**GRIDS["22.5"])
    assert {45.0, 112.5, 135.0} <= set(grid.angle_centres) and -135.0 in grid.theta_centres
    riser = plane(rectangle((0.0, 0.8), (0.3, 0.5), 2.0), 1)
    tread = plane(rectangle((0.0, 0.8), 0.3, (2.0, 2.3)), 2)
    ours = describe([riser, tread])
    theirs = describe([riser, tread], DescriptionParams(top_view="paper"))
    rel = {f.args[2] for f in ours.get("dr_xz", "pl00_2", "pl00_1", None)}
    rel_paper = {f.args[2] for f in theirs.get("dr_xz", "pl00_2", "pl00_1", None)}
    assert "north" in rel and "east" in rel_paper and "north" not in rel_paper
    assert set(ours.get("dr_xy")) == set(theirs.get("dr_xy"))


def test_frame_and_top_view_are_validated():
    with pytest.raises(InputError, match="frame"):
        DescriptionParams(frame="world")
    with pytest.raises(InputError, match="top_view"):
        DescriptionParams(top_view="north")
    params = DescriptionParams(frame="gravity", top_view="paper")
    assert DescriptionParams.from_dict(params.to_dict()) == params
