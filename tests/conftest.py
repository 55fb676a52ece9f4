import numpy as np
import pytest

from voxgrasp.objects import box
from voxgrasp.oriented_points import OrientedPoints


@pytest.fixture
def rng():
    return np.random.default_rng(1234)


def dense_box(size, n, rng, centre=(0.0, 0.0, 0.0)):
    """Oriented points on a box of the given size centred at ``centre`` (not standing on z=0)."""
    c = box(n, size=size, rng=rng)
    shift = np.asarray(centre, float) - np.array([0, 0, size[2] / 2])
    return OrientedPoints(c.points + shift, c.normals)
