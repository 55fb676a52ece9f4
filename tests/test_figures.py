import numpy as np

from voxgrasp.figures import plot_voxel_model, voxel_quads
from voxgrasp.objects import make_object
from voxgrasp.voxel_model import build_voxel_model


def _read_png(path):
    import matplotlib.image as mpimg

    return mpimg.imread(path)


def test_voxel_model_png_has_size_and_content(tmp_path):
    cloud = make_object("box", seed=0)
    m = build_voxel_model(cloud)
    path = tmp_path / "m.png"
    plot_voxel_model(m, path, cloud=cloud, size_px=(800, 400))
    img = _read_png(path)
    assert img.shape[:2] == (400, 800)
    # non-trivial: many pixels are neither white nor one flat colour
    rgb = img[..., :3].reshape(-1, 3)
    not_white = (rgb < 0.95).any(axis=1).mean()
    assert not_white > 0.05 and len(np.unique((rgb * 255).astype(int), axis=0)) > 100


def test_exposed_faces_of_a_block():
    mask = np.zeros((4, 4, 4), bool)
    mask[1:3, 1:3, 1:3] = True
    quads, owner = voxel_quads(mask)
    assert len(quads) == 6 * 4  # a 2x2x2 block shows 4 faces on each side
    assert mask[tuple(owner.T)].all()
