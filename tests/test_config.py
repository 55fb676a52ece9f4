import pytest

from voxgrasp.config import Config, config_from_dict, load_config
from voxgrasp.errors import VoxgraspError


def test_defaults_and_partial_tables(tmp_path):
    assert load_config(None) == Config()
    p = tmp_path / "c.toml"
    p.write_text("[voxel]\nvoxel_size = 0.01\nclose_gaps = 0\n")
    cfg = load_config(p)
    assert cfg.voxel.voxel_size == 0.01 and cfg.voxel.close_gaps == 0 and cfg.voxel.min_points == 3


@pytest.mark.parametrize(
    "data, message",
    [
        ({"voxle": {}}, "unknown key"),
        ({"voxel": {"min_points": 2.5}}, "integer"),
        ({"voxel": {"voxel_size": "5mm"}}, "number"),
        ({"voxel": 3}, "table"),
        ({"voxel": {"voxel_size": 50.0}}, "metres"),
    ],
)
def test_bad_configuration(data, message):
    with pytest.raises(VoxgraspError, match=message):
        config_from_dict(data)


def test_bad_toml(tmp_path):
    p = tmp_path / "c.toml"
    p.write_text("[voxel\n")
    with pytest.raises(VoxgraspError, match="not valid TOML"):
        load_config(p)
    with pytest.raises(VoxgraspError, match="no such configuration file"):
        load_config(tmp_path / "none.toml")
