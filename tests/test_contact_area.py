import numpy as np
import pytest

from voxgrasp.contact_area import combine_contacts, f1_contact_area, f6_tip_margin
from voxgrasp.errors import VoxgraspError


def test_eq2_cases():
    s0 = 2.0
    f = f1_contact_area([4.0, 2.0, 1.0, 0.5, 0.0], s0)
    assert f[0] == 1.0 and f[1] == 1.0
    assert f[2] == pytest.approx(np.e**2) and f[3] == pytest.approx(np.e**4)
    assert np.isinf(f[4])


def test_f1_decreases_with_area():
    s = np.linspace(0.01, 3, 200)
    f = f1_contact_area(s, 2.0)
    assert (np.diff(f) <= 0).all() and f.min() == 1.0


def test_the_smaller_pad_decides():
    np.testing.assert_array_equal(combine_contacts(np.array([1.0, 5.0]), np.array([3.0, 2.0])), [1.0, 2.0])


def test_continuous_form_meets_one_at_s0_without_the_jump():
    s0 = 2.0
    s = np.array([4.0, 2.0, 2.0 * (1 - 1e-9), 1.0, 0.5, 0.0])
    paper = f1_contact_area(s, s0)
    cont = f1_contact_area(s, s0, continuous=True)
    assert cont[0] == 1.0 and cont[1] == 1.0
    assert cont[2] == pytest.approx(1.0, abs=1e-6) and paper[2] == pytest.approx(np.e)  # the paper's jump, gone
    assert cont[3] == pytest.approx(np.e) and cont[4] == pytest.approx(np.e**3)
    np.testing.assert_allclose(cont[2:5], paper[2:5] / np.e)  # the same order below S0
    assert np.isinf(cont[5])


def test_continuous_form_is_monotone_and_at_least_one():
    s = np.linspace(0.01, 3, 200)
    f = f1_contact_area(s, 2.0, continuous=True)
    assert (np.diff(f) <= 0).all() and f.min() == 1.0 and np.isfinite(f).all()


def _tip_case(ahead1, ahead2):
    """Hand at the origin approaching along +x, pads 60 mm long: contacts `ahead` of the origin along x."""
    c1 = np.array([[ahead1, -0.02, 0.003]])
    c2 = np.array([[ahead2, 0.02, -0.004]])
    return c1, c2, np.zeros((1, 3)), np.array([[1.0, 0.0, 0.0]])


def test_f6_exact_values_at_the_fingertip_and_inside():
    # fingertip at +30 mm; margin 10 mm
    for a1, a2, m in ((0.0, 0.0, 0.030), (0.015, 0.0, 0.015), (0.025, 0.010, 0.005), (0.010, 0.030, 0.0), (-0.02, 0.02, 0.010)):
        f = f6_tip_margin(*_tip_case(a1, a2), pad_length=0.06, margin=0.01)
        assert f[0] == pytest.approx(np.exp(max(0.0, 1 - m / 0.01)))  # the contact nearer the fingertip decides
    assert f6_tip_margin(*_tip_case(0.03, 0.0), pad_length=0.06, margin=0.01)[0] == pytest.approx(np.e)


def test_f6_is_invariant_to_rigid_motions():
    rng = np.random.default_rng(3)
    c1 = rng.uniform(-0.02, 0.02, (20, 3)) + [0.01, 0, 0]
    c2 = rng.uniform(-0.02, 0.02, (20, 3)) + [0.02, 0, 0]
    o = np.zeros((20, 3))
    a = np.tile([1.0, 0, 0], (20, 1))
    before = f6_tip_margin(c1, c2, o, a, pad_length=0.06, margin=0.01)
    from scipy.spatial.transform import Rotation

    R = Rotation.random(random_state=4).as_matrix()
    t = np.array([0.3, -1.2, 0.5])
    after = f6_tip_margin(c1 @ R.T + t, c2 @ R.T + t, o @ R.T + t, a @ R.T, pad_length=0.06, margin=0.01)
    np.testing.assert_allclose(after, before)
    assert (before >= 1.0).all() and (before <= np.e + 1e-12).all()


def test_f6_refuses_a_bad_margin():
    with pytest.raises(VoxgraspError, match="tip margin"):
        f6_tip_margin(*_tip_case(0, 0), pad_length=0.06, margin=0.0)
