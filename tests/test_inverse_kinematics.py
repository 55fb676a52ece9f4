"""IK: round trips on reachable poses, approximate solutions of unreachable ones, limits, determinism."""

import math
from importlib import resources

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from voxgrasp.core.errors import VoxgraspError
from voxgrasp.robot.inverse_kinematics import IKConfig, solve_ik, solve_ik_batch
from voxgrasp.robot.model import load_robot, robot_config, yaw_pose

SIXDOF = str(resources.files("voxgrasp") / "data" / "robots" / "sixdof_demo.urdf")


@pytest.fixture(scope="module")
def mobile():
    return load_robot("katana-mobile")


@pytest.fixture(scope="module")
def katana():
    return load_robot("katana")


def _random_q(robot, rng):
    q = rng.uniform(robot.lower, robot.upper)
    if robot.n_base:
        q[:2] = rng.uniform(-0.5, 0.5, 2)
        q[2] = rng.uniform(-math.pi, math.pi)
    return q


def test_round_trip_on_the_8dof_chain(mobile):
    rng = np.random.default_rng(0)
    solved = 0
    for _ in range(40):
        q = _random_q(mobile, rng)
        start = mobile.neutral()
        start[:3] = q[:3] + rng.normal(0, 0.1, 3)
        res = solve_ik(mobile, mobile.tool_pose(q), q0=start, rng=rng)
        if res.solved:
            solved += 1
            T = mobile.tool_pose(res.q)
            assert np.linalg.norm(T[:3, 3] - mobile.tool_pose(q)[:3, 3]) <= 1e-3
            assert res.position_error <= 1e-3 and res.orientation_error <= 0.01
    assert solved >= 39


def test_round_trip_on_the_six_dof_arm():
    arm = load_robot(robot_config(SIXDOF, tool_frame="tool"))
    rng = np.random.default_rng(1)
    solved = sum(solve_ik(arm, arm.tool_pose(_random_q(arm, rng)), rng=rng).solved for _ in range(30))
    assert solved >= 29


def test_five_dof_arm_gets_the_approximate_solution(katana):
    # a pose the 5-DOF arm cannot take exactly: the approach turned 20 deg out of the arm's vertical plane
    q = np.array([0.2, 0.6, -0.9, 0.8, 0.3])
    T = katana.tool_pose(q)
    T_off = T.copy()
    T_off[:3, :3] = yaw_pose(0, 0, 0, math.radians(20))[:3, :3] @ T[:3, :3]
    res = solve_ik(katana, T_off, rng=np.random.default_rng(0), accept="approximate")
    assert not res.solved
    assert res.position_error < 2e-3  # position weighted above orientation
    assert math.radians(5) < res.orientation_error < math.radians(21)
    assert "approximate" in res.reason or "orientation" in res.reason


def test_unreachable_position_says_so(katana):
    T = yaw_pose(1.5, 0.0, 0.2, 0.0)
    res = solve_ik(katana, T, rng=np.random.default_rng(0))
    assert not res.solved and not res.approximate
    assert res.reason.startswith("out of reach")
    assert res.position_error > 0.8


@settings(max_examples=25, deadline=None)
@given(x=st.floats(-1.5, 1.5), y=st.floats(-1.5, 1.5), z=st.floats(-0.5, 1.2), yaw=st.floats(-3.1, 3.1))
def test_joint_limits_never_violated(x, y, z, yaw):
    robot = _KATANA
    res = solve_ik(robot, yaw_pose(x, y, z, yaw), IKConfig(restarts=1, max_iterations=30), rng=np.random.default_rng(0))
    assert np.all(res.q >= robot.lower - 1e-12) and np.all(res.q <= robot.upper + 1e-12)


_KATANA = load_robot("katana")


def test_same_seed_same_answer(katana):
    T = yaw_pose(0.3, 0.1, 0.1, 0.4)
    a = solve_ik(katana, T, rng=np.random.default_rng(5))
    b = solve_ik(katana, T, rng=np.random.default_rng(5))
    np.testing.assert_array_equal(a.q, b.q)


def test_fixed_base_joints_do_not_move(mobile):
    q0 = mobile.neutral()
    q0[:3] = [0.3, -0.2, 0.5]
    active = np.ones(8, dtype=bool)
    active[:3] = False
    res = solve_ik(mobile, mobile.tool_pose(q0 + np.r_[0, 0, 0, 0.2, 0.3, -0.4, 0.2, 0.1]), q0=q0, active=active)
    np.testing.assert_array_equal(res.q[:3], q0[:3])


def test_batch_matches_targets(mobile):
    rng = np.random.default_rng(2)
    qs = [_random_q(mobile, rng) for _ in range(10)]
    q0 = mobile.neutral()
    targets = np.array([mobile.tool_pose(q) for q in qs])
    out = solve_ik_batch(mobile, targets, q0=q0, rng=rng)
    assert len(out) == 10 and sum(r.solved for r in out) >= 9


def test_bad_ik_input(katana):
    with pytest.raises(VoxgraspError):
        solve_ik(katana, np.eye(3))
    with pytest.raises(VoxgraspError):
        IKConfig(position_tolerance=0)
