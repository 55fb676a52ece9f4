import numpy as np
import pytest

from voxgrasp.objects import paper_mesh
from voxgrasp.shape_error import PAPER_SHAPE_ERROR
from voxgrasp.ycb import graspable_names, load_ycb, observed_cloud, place_mesh, ycb_names


def test_78_objects_and_the_graspable_filter():
    names = ycb_names()
    ok = graspable_names()
    assert len(names) == 78
    assert "005_tomato_soup_can" in ok and "025_mug" not in ok and "054_softball" not in ok
    assert 60 <= len(ok) <= 75


def test_resting_pose_is_on_the_table_and_stable():
    obj = load_ycb("008_pudding_box")  # a box: rests on its largest face
    v = obj.vertices
    assert v[:, 2].min() == pytest.approx(0.0, abs=1e-9)
    ext = v.max(0) - v.min(0)
    assert ext[2] == pytest.approx(min(ext), abs=2e-3)  # lying flat: the thinnest side is vertical
    np.testing.assert_allclose((v.max(0) + v.min(0))[:2] / 2, 0, atol=1e-9)


def test_a_bottle_lies_down():
    v, f = paper_mesh("bottle")
    obj = place_mesh("bottle", v, f)
    ext = obj.vertices.max(0) - obj.vertices.min(0)
    assert ext[2] == pytest.approx(0.040, abs=1e-3)  # on its side: lower centre of mass than upright


def test_observed_cloud_hides_the_underside():
    obj = load_ycb("008_pudding_box")
    c = observed_cloud(obj, n_points=5000, seed=0)
    assert not ((c.points[:, 2] < 0.002) & (c.normals[:, 2] < -0.7)).any()
    assert len(c) < 5000
    noisy = observed_cloud(obj, n_points=5000, seed=0, shape_error=PAPER_SHAPE_ERROR)
    assert len(noisy) == len(c) and not np.allclose(noisy.points, c.points)
