"""Pick and carry in MuJoCo: the world's arm is the robot model's, walls cover the map, the shipped room's pick."""

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from voxgrasp.core.errors import VoxgraspError
from voxgrasp.core.hand import HandConfig
from voxgrasp.robot.model import load_robot
from voxgrasp.sim.convex import convex_hull, ConvexParts
from voxgrasp.sim.pick_world import PickSimConfig, PickWorld, build_pick_xml, read_urdf_chain, wall_boxes


def _cube_parts():
    v = np.array([[x, y, z] for x in (-0.02, 0.02) for y in (-0.02, 0.02) for z in (0.0, 0.04)])
    hv, hf = convex_hull(v)
    return ConvexParts((hv,), (hf,), "hull")


def _world(robot, desk_height=0.75):
    c = robot.config
    urdf = c.urdf or str(__import__("importlib").resources.files("voxgrasp") / "data" / "robots" / "katana_6m180.urdf")
    T = np.eye(4)
    T[:3, 3] = (3.0, 0.0, desk_height)
    return PickWorld(urdf=urdf, tool_frame=c.tool_frame, hand2tool=robot.hand2tool,
                     mount_xyz=(c.mount_xyz[0], c.mount_xyz[1], c.mount_xyz[2] + desk_height), mount_yaw=c.mount_yaw,
                     base_shape="disc", base_radius=0.25, base_length=0.5, base_width=0.4,
                     capsule_radii=(0.07, 0.045, 0.04, 0.035, 0.035), gripper_end=0.055, hand=HandConfig(),
                     walls=None, resolution=0.05, origin=(0.0, 0.0), wall_height=1.5,
                     desk_rect=(2.8, 3.2, -0.2, 0.2), desk_height=desk_height, parts=_cube_parts(), obj2world=T)


@pytest.fixture(scope="module")
def mobile():
    return load_robot("katana-mobile")


@settings(max_examples=15, deadline=None)
@given(st.lists(st.floats(0, 1), min_size=8, max_size=8))
def test_the_mujoco_arm_is_the_robot_model(u):
    """FK of the world's arm (hand site) = pinocchio's hand pose, moved up by the desk height (REP 103)."""
    import mujoco

    robot = load_robot("katana-mobile")
    lo = np.r_[-2.0, -2.0, -3.0, robot.lower[3:]]
    hi = np.r_[2.0, 2.0, 3.0, robot.upper[3:]]
    q = lo + np.array(u) * (hi - lo)
    xml, names = build_pick_xml(_world(robot, 0.75))
    assert names == list(robot.joint_names[3:])
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    for n, v in zip(["base_x", "base_y", "base_yaw"] + names, q):
        d.qpos[m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)]] = v
    mujoco.mj_kinematics(m, d)
    sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "hand")
    want = robot.hand_pose(q)
    np.testing.assert_allclose(d.site_xpos[sid], want[:3, 3] + [0, 0, 0.75], atol=1e-9)
    np.testing.assert_allclose(d.site_xmat[sid].reshape(3, 3), want[:3, :3], atol=1e-9)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 10_000), st.floats(0.0, 0.6))
def test_wall_boxes_cover_exactly_the_occupied_cells(seed, p):
    occ = np.random.default_rng(seed).random((13, 17)) < p
    cover = np.zeros_like(occ, dtype=int)
    for r0, r1, c0, c1 in wall_boxes(occ):
        cover[r0:r1, c0:c1] += 1
    np.testing.assert_array_equal(cover, occ.astype(int))  # every occupied cell once, nothing else


def test_a_prismatic_arm_is_refused(tmp_path):
    urdf = tmp_path / "p.urdf"
    urdf.write_text('<robot name="p"><link name="a"/><link name="b"/><joint name="j" type="prismatic">'
                    '<parent link="a"/><child link="b"/><axis xyz="1 0 0"/><limit lower="0" upper="1" velocity="1" effort="1"/>'
                    '</joint></robot>')
    with pytest.raises(VoxgraspError, match="prismatic"):
        read_urdf_chain(str(urdf), "b")


def test_pick_box_in_the_room_from_the_cli(tmp_path, capsys):
    from voxgrasp.cli.main import main

    rc = main(["pick", "--object", "box", "--out", str(tmp_path)])
    out = capsys.readouterr().out
    data = json.loads((tmp_path / "pick.json").read_text())
    assert rc == 0, out
    assert data["success"] and [s["name"] for s in data["stages"]] == \
        ["drive", "reach", "approach", "close", "lift", "carry", "place"]
    assert all(s["success"] for s in data["stages"])
    assert data["sim_contacts_of_arm_links"] == []
    d = data["reached_vs_requested"]
    assert 0 <= d["position_m"] <= 3e-3 and 0 <= d["angle_rad"] <= 0.26
    assert np.asarray(data["requested_hand2world"]).shape == (4, 4)
    # REP 103: the reached grasp lies above the desk top, which is 0.75 m above the floor
    assert data["reached_hand2world"][2][3] > 0.75
    jt = data["joint_trajectory"]
    assert [s["name"] for s in jt["stages"]] == ["reach", "approach", "lift", "carry"]
    assert len(jt["q"][0]) == len(jt["joint_names"]) == 8
    # the strip when this process could render (a GL context made earlier in the same process may prevent it),
    # and then the report names it; never a report naming a strip that is not there
    strip = tmp_path / "pick-strip.png"
    assert (data["picture_strip"] is None and not strip.exists()) or strip.stat().st_size > 1000
    assert data["timings_s"]["total"] < 60


def test_a_too_heavy_object_fails_at_the_lift_with_its_reason():
    from voxgrasp.eval.pick import PickConfig, run_pick
    from voxgrasp.sim.pick import PickSimConfig as SimCfg

    # 10 N per pad at friction 0.8 holds at most 16 N: a 3 kg box (29 N) slides out of the jaw
    res = run_pick(PickConfig(mass=3.0), sim_config=SimCfg(render=False))
    stages = res.report["stages"]
    assert not res.report["success"]
    assert stages[-1]["name"] == "lift" and not stages[-1]["success"]
    assert "rose" in stages[-1]["reason"]
    assert all(s["success"] for s in stages[:-1])


def test_a_pick_at_the_desks_end_carries_sideways():
    from voxgrasp.eval.pick import PickConfig, run_pick
    from voxgrasp.sim.pick import PickSimConfig as SimCfg

    # 0.13 m from the desk's west end (x 3.6): the base stands west of the desk, so carrying along the desk
    # (+x) would drive it into the desk and -x puts the object off it; the drop-off is found sideways
    res = run_pick(PickConfig(object_pose=(3.73, 2.58, 0.0, 2.59)), sim_config=SimCfg(render=False))
    report = res.report
    assert report["success"], report["stages"]
    drop = np.array(report["drop_off_m"])
    assert abs(drop[0] - 3.73) < 1e-6 and 0.2 - 1e-6 <= abs(drop[1] - 2.58) <= 0.3 + 1e-6
    # a drop-off that cannot be used is named with its reason, for every carry pose tried
    off = run_pick(PickConfig(object_pose=(3.73, 2.58, 0.0, 2.59), drop_off=(3.0, 2.58)),
                   sim_config=SimCfg(render=False)).report
    assert not off["success"] and off["stages"][0]["reason"] == "no candidate grasp passed the trajectory checks"
    # (a candidate the trajectory checks reject before the drop-off is chosen names that reason instead)
    named = [c["rejected"].count("(3.00, 2.58) off the desk") for c in off["candidates"]]
    assert off["candidates"] and sum(n == 3 for n in named) >= 1
    assert all(n == 3 or (n == 0 and "arm contact along the trajectory" in c["rejected"])
               for n, c in zip(named, off["candidates"]))


def test_random_placements_lie_on_the_desk_and_repeat_with_the_seed():
    from voxgrasp.eval.pick import evaluation_markdown, random_placements
    from voxgrasp.robot.base_motion import example_room_path

    a = random_placements(example_room_path(), 20, np.random.default_rng(3))
    b = random_placements(example_room_path(), 20, np.random.default_rng(3))
    assert a == b
    xy = np.array([p[:2] for p in a])
    # the room's desk: x 3.6-4.6, y 2.25-2.75; 0.12 m from its edges
    assert (xy[:, 0] >= 3.72 - 1e-9).all() and (xy[:, 0] <= 4.48 + 1e-9).all()
    assert (xy[:, 1] >= 2.37 - 1e-9).all() and (xy[:, 1] <= 2.63 + 1e-9).all()
    assert all(p[2] == 0.0 and -math.pi <= p[3] <= math.pi for p in a)
    ev = {"seed": 0, "placements": 1, "map": "m", "rows": [
        {"object": "box", "object_pose": [4.0, 2.5, 0.0, 0.1], "success": False, "failed_stage": "lift",
         "reason": "the object rose 3 mm", "free_hand_judge": "success", "arm_link_contacts": 0}],
        "summary": {"box": {"picks": 1, "success": 0, "free_hand_held": 1, "arm_link_contacts": 0}}}
    md = evaluation_markdown(ev)
    assert "| box | (4.00, 2.50, 0.10) | failed | lift: the object rose 3 mm | success | 0 |" in md


def test_evaluate_pick_mode_on_a_ycb_object_writes_its_report(tmp_path):
    from voxgrasp.cli.main import main

    rc = main(["evaluate", "005_tomato_soup_can", "--pick", "1", "--out", str(tmp_path), "--tag", "t"])
    assert rc == 0
    ev = json.loads((tmp_path / "evaluate-pick-t.json").read_text())
    (row,) = ev["rows"]
    assert row["object"] == "005_tomato_soup_can" and row["placement"] == 0
    assert {"success", "failed_stage", "free_hand_judge", "arm_link_contacts", "reached_vs_requested"} <= set(row)
    assert ev["summary"]["all"]["picks"] == 1 and 0.0 <= ev["summary"]["all"]["success_rate"] <= 1.0
    assert ev["configuration"]["search"]["surface_clearance"] == 0.002  # the default preset
    assert "picks carried and placed" in (tmp_path / "evaluate-pick-t.md").read_text()


def test_evaluate_pick_mode_refuses_what_it_would_ignore(tmp_path, capsys):
    from voxgrasp.cli.main import main

    box = tmp_path / "box.stl"
    import trimesh

    trimesh.creation.box((0.03, 0.05, 0.04)).export(box)
    for argv, match in ((["box", "--pick", "1", "--pose", "settled"], "does not take --pose"),
                        (["box", "--pick", "1", "--seeds", "3"], "does not take --seeds"),
                        ([str(box), "--pick", "1"], "not mesh files")):
        assert main(["evaluate", *argv, "--out", str(tmp_path / "o")]) == 2
        err = capsys.readouterr().err
        assert match in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "o").exists()
