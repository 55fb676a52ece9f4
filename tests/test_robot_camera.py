"""The robot's own camera: views reached by IK, each pose from forward kinematics."""

import numpy as np
import pytest

from voxgrasp.core.errors import VoxgraspError
from voxgrasp.eval.robot_camera import WristCamera, reach_views
from voxgrasp.robot.model import load_robot
from voxgrasp.robot.search import object_pose

OBJ2WORLD = object_pose(4.1, 2.5, 0.0, 0.0)


@pytest.fixture(scope="module")
def robot():
    return load_robot("katana-mobile")


def _camera_of(robot, q, camera=WristCamera()):
    """world2cam (object frame) of the camera at FK(q): the oracle."""
    cam2room = robot.hand_pose(q) @ camera.cam2hand_matrix
    return np.linalg.inv(np.linalg.inv(OBJ2WORLD) @ cam2room)


def test_a_view_the_robot_can_take_is_reached_and_reported_at_its_fk(robot):
    arm = robot.neutral()[robot.n_base:].copy()
    q = robot.configuration(np.array([3.3, 2.5, 0.0]), arm)
    wanted = _camera_of(robot, q)
    (r,) = reach_views([wanted], obj2world=OBJ2WORLD, robot=robot)
    assert r.reachable and r.reason == "ok"
    assert r.position_error < 0.003 and r.view_error_deg < 1.0
    # the reported view is the camera at the solution's own FK, not the wanted one
    np.testing.assert_allclose(r.world2cam, _camera_of(robot, r.q), atol=1e-9)


def test_a_view_out_of_reach_is_left_out_with_its_reason(robot):
    wanted = np.eye(4)  # world2cam of a camera 2 m above the object looking straight down (CV: z forward)
    wanted[:3, :3] = np.diag([1.0, -1.0, -1.0])
    wanted[:3, 3] = -wanted[:3, :3] @ [0.0, 0.0, 2.0]
    (r,) = reach_views([wanted], obj2world=OBJ2WORLD, robot=robot)
    assert not r.reachable and "from the wanted view" in r.reason


def test_bad_cameras_are_refused():
    with pytest.raises(VoxgraspError):
        WristCamera(cam2hand=tuple(np.zeros(16)))
    with pytest.raises(VoxgraspError):
        WristCamera(max_position_error=0.0)


def test_the_next_view_loop_takes_only_views_the_robot_reaches():
    from voxgrasp.eval.perception_loop import next_view_figures

    out = next_view_figures(seed=0, robot=True)
    assert 1 <= out["views_used"] == len(out["robot_views"]) <= out["candidates_reachable"] <= 24
    assert all(v["reachable"] and v["position_error_m"] <= 0.03 for v in out["robot_views"])


def test_strict_view_counts_report_the_full_cloud_and_each_view_count():
    from voxgrasp.eval.perception_loop import strict_view_count_figures
    from voxgrasp.sim.strict import STRICT_FAIL_REASONS

    (row,) = strict_view_count_figures(["005_tomato_soup_can"], view_counts=(1, 2), seed=0)
    assert row["object"] == "005_tomato_soup_can" and 2 <= row["views_reachable"] <= 8
    known = set(STRICT_FAIL_REASONS) | {"no_grasp"}
    assert row["full_cloud"] in known and row["views_1"] in known and row["views_2"] in known
