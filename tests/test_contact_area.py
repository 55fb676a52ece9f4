import numpy as np
import pytest

from voxgrasp.contact_area import combine_contacts, f1_contact_area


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
