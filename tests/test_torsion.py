"""F6, gravity's torque about the grasp axis against the pads' torsional friction: analytic cases and an
independent oracle (the moment of the weight about the axis as a cross product)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from voxgrasp.core.errors import VoxgraspError
from voxgrasp.core.scoring.torsion import G, f6_torsion

TOL = np.deg2rad(10.0)
DISC = math.pi * 0.01**2  # a patch of radius 10 mm


def test_a_horizontal_axis_by_hand():
    # axis along x; the centre of mass 20 mm beside its vertical plane (its height does not matter)
    c1, c2 = np.array([[0.0, 0, 0]]), np.array([[0.03, 0, 0]])
    got = f6_torsion(c1, c2, [DISC], [DISC], np.array([0.01, 0.02, 0.5]), 1.0, friction=0.5, squeeze_force=10.0,
                     vertical_tolerance=TOL)
    # (2/3) 0.5 * 10 N * (10 + 10) mm = 0.0667 N m against 1 kg * g * 20 mm
    assert got[0] == pytest.approx(1.0 + 1.0 * G * 0.02 / ((2 / 3) * 0.5 * 10.0 * 0.02))


def test_one_where_gravity_has_no_moment_about_the_axis():
    c1 = np.array([[0.0, 0, 0], [0.0, 0, 0], [0.0, 0, 0]])
    c2 = np.array([[0.03, 0, 0], [0.0, 0, 0.03], [0.0, 0.001, 0.03]])  # horizontal, vertical, within 10° of it
    com = np.array([0.05, 0.0, 0.02])  # in the first axis's vertical plane
    np.testing.assert_array_equal(f6_torsion(c1, c2, [DISC] * 3, [DISC] * 3, com + [0, 0, 0], 2.0, friction=0.5,
                                             squeeze_force=10.0, vertical_tolerance=TOL)[[0]], [1.0])
    got = f6_torsion(c1, c2, [DISC] * 3, [DISC] * 3, com + [0, 0.04, 0], 2.0, friction=0.5, squeeze_force=10.0,
                     vertical_tolerance=TOL)
    assert got[0] > 1.0 and got[1] == 1.0 and got[2] == 1.0


def test_no_contact_area_with_a_moment_is_infeasible():
    got = f6_torsion(np.zeros((1, 3)), np.array([[0.03, 0, 0]]), [0.0], [0.0], np.array([0, 0.01, 0]), 0.5,
                     friction=0.5, squeeze_force=10.0, vertical_tolerance=TOL)
    assert got[0] == np.inf


def test_refuses_priors_that_are_not_physical():
    with pytest.raises(VoxgraspError):
        f6_torsion(np.zeros((1, 3)), np.ones((1, 3)), [DISC], [DISC], np.zeros(3), 1.0, friction=0.0,
                   squeeze_force=10.0, vertical_tolerance=TOL)


unit = st.floats(-0.1, 0.1, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(st.tuples(unit, unit, unit), st.tuples(unit, unit, unit), st.tuples(unit, unit, unit),
       st.floats(1e-5, 3e-3), st.floats(1e-5, 3e-3), st.floats(0.0, 3.0), st.floats(0.2, 1.5), st.floats(1.0, 50.0))
def test_against_the_moment_of_the_weight_about_the_axis(a, b, com, s1, s2, mass, mu, force):
    c1, c2, com = np.array(a), np.array(b), np.array(com)
    axis = c2 - c1
    n = np.linalg.norm(axis)
    if n < 1e-3:
        return
    u = axis / n
    got = f6_torsion(c1[None], c2[None], [s1], [s2], com, mass, friction=mu, squeeze_force=force, vertical_tolerance=TOL)[0]
    if math.hypot(u[0], u[1]) <= math.sin(TOL):
        assert got == 1.0
        return
    moment = abs(np.dot(np.cross(com - c1, [0.0, 0.0, -mass * G]), u))
    capacity = (2 / 3) * mu * force * (math.sqrt(s1 / math.pi) + math.sqrt(s2 / math.pi))
    assert got == pytest.approx(1.0 + moment / capacity, rel=1e-9, abs=1e-12)
    # the same about the reversed axis, and the same after a turn about the vertical and a shift
    t = 0.7
    R = np.array([[math.cos(t), -math.sin(t), 0], [math.sin(t), math.cos(t), 0], [0, 0, 1]])
    back = f6_torsion(c2[None], c1[None], [s2], [s1], com, mass, friction=mu, squeeze_force=force, vertical_tolerance=TOL)[0]
    moved = f6_torsion((R @ c1 + 0.2)[None], (R @ c2 + 0.2)[None], [s1], [s2], R @ com + 0.2, mass, friction=mu,
                       squeeze_force=force, vertical_tolerance=TOL)[0]
    assert back == pytest.approx(got, rel=1e-9) and moved == pytest.approx(got, rel=1e-9, abs=1e-12)
