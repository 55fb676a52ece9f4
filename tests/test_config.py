import pytest

from voxgrasp.core.config import Config, config_from_dict, load_config
from voxgrasp.core.errors import VoxgraspError


def test_defaults_and_partial_tables(tmp_path):
    assert load_config(None) == load_config("default")
    assert load_config("paper") == Config()  # the paper's method is every key's documented default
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


def test_robot_table_changes_only_what_it_names(tmp_path):
    from voxgrasp.core.config import load_config
    from voxgrasp.robot.search import RobotSearchConfig

    p = tmp_path / "c.toml"
    p.write_text('[robot]\nname = "katana-mobile"\nobject_pose = [1.0, 0.5, 0.0, 0.0]\n'
                 '[robot.base]\nradii = [0.3, 0.4]\n[robot.ik]\norientation_weight = 0.1\n[robot.f3]\nmode = "lift"\n')
    c = load_config(p)
    default = RobotSearchConfig()
    assert c.robot.name == "katana-mobile" and c.robot.object_pose == (1.0, 0.5, 0.0, 0.0)
    assert c.robot.base.radii == (0.3, 0.4) and c.robot.f3.mode == "lift"
    assert c.robot.ik.orientation_weight == 0.1
    assert c.robot.ik.restarts == default.ik.restarts and c.robot.ik.max_iterations == default.ik.max_iterations


def test_presets_by_name():
    from pathlib import Path

    from voxgrasp import PlanConfig
    from voxgrasp.core.config import PRESETS

    assert load_config("paper") == PlanConfig()  # the paper's method is the defaults of every table
    assert load_config("balanced") == load_config(Path(__file__).parents[1] / "examples" / "balanced.toml")
    assert set(PRESETS) == {"default", "paper", "balanced"}
    with pytest.raises(VoxgraspError, match="nor a preset"):
        load_config("no-such-preset")
