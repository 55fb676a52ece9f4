"""The base footprint against occupied squares: exact tests, blocked cells, paths in the room, implausible map scales."""

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from voxgrasp.core.errors import VoxgraspError
from voxgrasp.robot.base_motion import (EXAMPLE_ROOM_START, OccupancyMap, cost_field, example_room,
                                         example_room_path, read_map, write_map)
from voxgrasp.robot.footprint import Footprint, blocked_cells, check_map_scale, footprint_clear, refine_map


def _one_cell(res=0.1, n=20, at=(10, 10)):
    occ = np.zeros((n, n), dtype=bool)
    occ[at] = True
    return OccupancyMap(occ, res, np.zeros(2))


def test_disc_next_to_a_square_corner():
    # the square [1.0, 1.1]^2; a disc of 0.25 whose centre is 0.25 from the corner along the diagonal
    grid = _one_cell()
    d = 0.25 / math.sqrt(2)
    ok = footprint_clear(grid, np.array([[1.1 + d + 1e-6, 1.1 + d + 1e-6, 0.0]]), Footprint("disc", 0.25))
    bad = footprint_clear(grid, np.array([[1.1 + d - 1e-3, 1.1 + d - 1e-3, 0.0]]), Footprint("disc", 0.25))
    assert ok[0] and not bad[0]
    # the cell *centre* is 0.25 + 0.0707 away there: growing centres by the radius would call it clear
    assert math.hypot(1.1 + d - 1e-3 - 1.05, 1.1 + d - 1e-3 - 1.05) > 0.25 + 0.05


def _brute(grid, pose, fp, n=120):
    """Reference: sample the footprint densely; True when no sample lies inside an occupied square
    (or outside the map)."""
    x, y, yaw = pose
    if fp.shape == "disc":
        r = np.sqrt(np.linspace(0, 1, n)) * fp.radius
        t = np.linspace(0, 2 * np.pi, n, endpoint=False)
        pts = np.stack([x + np.outer(r, np.cos(t)).ravel(), y + np.outer(r, np.sin(t)).ravel()], axis=1)
    else:
        u, v = np.meshgrid(np.linspace(-0.5, 0.5, n) * fp.length, np.linspace(-0.5, 0.5, n) * fp.width)
        c, s = math.cos(yaw), math.sin(yaw)
        pts = np.stack([x + c * u.ravel() - s * v.ravel(), y + s * u.ravel() + c * v.ravel()], axis=1)
    rc = grid.cell(pts)
    if not grid.inside(rc).all():
        return False
    return not grid.occupied[rc[:, 0], rc[:, 1]].any()


@settings(max_examples=60, deadline=None)
@given(st.floats(0.6, 1.4), st.floats(0.6, 1.4), st.floats(-3.1, 3.1), st.sampled_from(["disc", "rectangle"]))
def test_footprint_clear_agrees_with_dense_sampling(x, y, yaw, shape):
    grid = _one_cell()
    fp = Footprint(shape, radius=0.25, length=0.5, width=0.3)
    exact = bool(footprint_clear(grid, np.array([[x, y, yaw]]), fp)[0])
    brute = _brute(grid, (x, y, yaw), fp)
    # sampling can miss a sliver overlap (then brute says clear, exact says not), never the other way round
    if exact:
        assert brute
    elif brute:
        # a miss of sampling: the footprint shrunk by 1 cm must then be clear
        small = Footprint(shape, radius=0.24, length=0.48, width=0.28)
        assert _brute(grid, (x, y, yaw), small, n=60)


def test_rectangle_in_a_corridor_fits_lengthwise_only():
    occ = np.zeros((40, 40), dtype=bool)
    occ[:, :15] = True   # corridor between x = 1.5 and 2.5 m (1 m wide) at 0.1 m cells
    occ[:, 25:] = True
    grid = OccupancyMap(occ, 0.1, np.zeros(2))
    fp = Footprint("rectangle", length=1.2, width=0.6)
    along, across = footprint_clear(grid, np.array([[2.0, 2.0, math.pi / 2], [2.0, 2.0, 0.0]]), fp)
    assert along and not across
    assert not footprint_clear(grid, np.array([[2.0, 2.0, math.pi / 2]]), Footprint("disc", 0.6))[0]


@settings(max_examples=20, deadline=None)
@given(st.floats(0.05, 0.4), st.integers(0, 10_000))
@example(0.05000000000000001, 0)
def test_blocked_cells_are_exactly_those_with_a_point_near_an_obstacle(radius, seed):
    rng = np.random.default_rng(seed)
    occ = rng.random((24, 24)) < 0.03
    grid = OccupancyMap(occ, 0.05, np.zeros(2))
    blocked = blocked_cells(grid, radius)
    fp = Footprint("disc", radius)
    # sound: a disc centred anywhere in a free cell is clear
    free = np.argwhere(~blocked)
    if len(free):
        pick = free[rng.integers(0, len(free), 40)]
        pts = grid.origin + (pick[:, ::-1] + rng.random((40, 2))) * grid.resolution
        assert footprint_clear(grid, np.c_[pts, np.zeros(40)], fp).all()
    # tight: in a blocked cell, the point nearest the obstacles has the disc meeting them (or leaving the map)
    res = grid.resolution
    occ_rc = np.argwhere(occ)
    for r, c in np.argwhere(blocked)[:: max(1, int(blocked.sum()) // 30)]:
        # the gap to the map's outside in whole cells, times res: the same float as blocked_cells' own (a
        # position difference rounds otherwise: at radius = one cell + 1e-17, Hypothesis found a cell one cell
        # from the border that the border blocks but 24 res - 22 res - res > radius said it did not reach)
        edge = min(c, r, 23 - c, 23 - r) * res
        if edge < radius:
            continue  # near the map's border: the outside counts as occupied
        gaps = np.maximum(np.abs(occ_rc[:, ::-1] - [c, r]) - 1, 0) * res
        assert (np.hypot(gaps[:, 0], gaps[:, 1]) < radius).any()


def test_room_paths_keep_the_disc_off_the_walls():
    room = example_room()
    fp = Footprint("disc", 0.25)
    field = cost_field(room, np.array(EXAMPLE_ROOM_START), footprint=fp)
    for goal in ([4.1, 1.9, 1.57], [4.1, 3.1, -1.57], [5.2, 0.5, 0.0]):
        f4, path = field.path_f4(np.array(goal))
        assert np.isfinite(f4) and path is not None
        samples = np.vstack([np.linspace(a, b, 200) for a, b in zip(path[:-1], path[1:])])
        assert footprint_clear(room, np.c_[samples, np.zeros(len(samples))], fp).all()


def test_goal_touching_the_desk_is_refused():
    room = example_room()
    field = cost_field(room, np.array(EXAMPLE_ROOM_START), footprint=Footprint("disc", 0.25))
    # the desk's south edge is y = 2.25: a base centre 0.24 m below it meets the desk, 0.26 m does not
    f = field.f4(np.array([[4.1, 2.25 - 0.24, 0.0], [4.1, 2.25 - 0.26, 0.0]]))
    assert not np.isfinite(f[0]) and np.isfinite(f[1])


@pytest.mark.parametrize("factor, match", [(10.0, "coarser than the robot's base"), (0.1, "too small for a robot base")])
def test_a_map_ten_times_off_scale_is_refused(tmp_path, factor, match):
    room = read_map(example_room_path())
    wrong = OccupancyMap(room.occupied, room.resolution * factor, room.origin)
    write_map(tmp_path / "wrong.yaml", wrong)
    with pytest.raises(VoxgraspError, match=match) as info:
        cost_field(read_map(tmp_path / "wrong.yaml"), np.array([0.5, 0.5, 0.0]) * factor)
    assert "\n" not in str(info.value)
    check_map_scale(room, Footprint("disc", 0.25))  # the shipped room is fine


def test_refine_keeps_the_occupied_area():
    room = example_room()
    fine = refine_map(room, 0.0125)
    assert fine.resolution == pytest.approx(0.0125)
    assert fine.occupied.sum() * fine.resolution ** 2 == pytest.approx(room.occupied.sum() * room.resolution ** 2)
    assert fine.extent() == pytest.approx(room.extent())


def test_a_disc_that_touches_a_square_is_not_clear():
    # found by Hypothesis: the disc's rim exactly on the square's corner, (1.0, 0.75) with radius 0.25
    grid = _one_cell()
    assert not footprint_clear(grid, np.array([[1.0, 0.75, 0.0]]), Footprint("disc", 0.25))[0]
    assert footprint_clear(grid, np.array([[1.0, 0.75 - 1e-6, 0.0]]), Footprint("disc", 0.25))[0]


@settings(max_examples=25, deadline=None)
@given(st.floats(0.02, 0.5), st.integers(1, 30), st.integers(1, 30), st.integers(0, 10_000))
def test_blocked_cells_equal_the_dilation_by_the_element_offset_by_offset(radius, h, w, seed):
    # the oracle: OR of the padded occupancy shifted by every offset of the element (the definition, cell by cell)
    rng = np.random.default_rng(seed)
    occ = rng.random((h, w)) < 0.05
    res = 0.05
    grid = OccupancyMap(occ, res, np.zeros(2))
    n = int(math.ceil(radius / res)) + 1
    padded = np.pad(occ, n, constant_values=True)
    want = np.zeros((h, w), bool)
    for di in range(-n, n + 1):
        for dj in range(-n, n + 1):
            a, b = max(abs(di) - 1, 0) * res, max(abs(dj) - 1, 0) * res
            if a ** 2 + b ** 2 < radius ** 2 or (di == 0 and dj == 0):
                want |= padded[n + di: n + di + h, n + dj: n + dj + w]
    np.testing.assert_array_equal(blocked_cells(grid, radius), want)
