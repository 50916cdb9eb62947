"""Bus and drive configuration: the committed file loads; bad values are refused by name."""
import math
from pathlib import Path

import pytest
from robot_driver import bus_config
from robot_driver.bus_config import ConfigError
import yaml

CONFIG = Path(__file__).resolve().parents[3] / 'config' / 'robot_driver.yaml'


def test_committed_config_loads_with_simulation_defaults():
    cfg = bus_config.load_file(CONFIG)
    assert ((cfg.bus.interface, cfg.bus.channel, cfg.bus.bitrate)
            == ('remote', 'ws://127.0.0.1:54321/', 1000000))
    assert cfg.bus.sync_period == 0.01 and cfg.command_timeout == 0.1
    assert (cfg.bus.master_node_id, cfg.insertion.node_id, cfg.rotation.node_id) == (1, 2, 3)
    assert cfg.insertion.scaling.to_counts(0.002) == 4096
    assert cfg.rotation.scaling.to_counts(2 * math.pi) == 4096
    assert (cfg.insertion.limits.min_position, cfg.insertion.limits.max_position) == (0.0, 0.15)
    assert cfg.rotation.limits.max_position == math.inf
    assert bus_config.load(
        yaml.safe_load(CONFIG.read_text())['robot_driver']['ros__parameters']) == cfg


def test_flat_dotted_names_as_ros_gives_them():
    cfg = bus_config.load({'bus.interface': 'socketcan', 'bus.channel': 'can0',
                           'insertion.pitch': 0.004})
    assert (cfg.bus.interface, cfg.bus.channel) == ('socketcan', 'can0')
    assert cfg.insertion.scaling.to_counts(0.004) == 4096


@pytest.mark.parametrize('params, words', [
    ({'insertion': {'pitch': 0.0}}, ["'insertion.pitch'", '0.0', '> 0']),
    ({'insertion': {'pitch': -0.002}}, ["'insertion.pitch'", '-0.002']),
    ({'rotation': {'node_id': 2}}, ["'rotation.node_id'", '2', 'duplicate', 'insertion.node_id']),
    ({'insertion': {'node_id': 1}}, ["'insertion.node_id'", 'duplicate', 'bus.master_node_id']),
    ({'bus': {'interface': 'vcan_nonexistent'}},
     ["'bus.interface'", 'vcan_nonexistent', 'unknown']),
    ({'insertion': {'node_id': 0}}, ["'insertion.node_id'", '0', '>= 1']),
    ({'rotation': {'node_id': 128}}, ["'rotation.node_id'", '128', '<= 127']),
    ({'rotation': {'node_id': 3.0}}, ["'rotation.node_id'", 'integer']),
    ({'bus': {'sync_period': 0}}, ["'bus.sync_period'", '0']),
    ({'insertion': {'max_position': -0.1}},
     ["'insertion.max_position'", '-0.1', 'insertion.min_position']),
    ({'rotation': {'consumer_heartbeat_timeout': 0.01}},
     ["'rotation.consumer_heartbeat_timeout'", '0.01', 'bus.master_heartbeat_period']),
    ({'rotation': {'max_velocity': 1e7}}, ["'rotation.max_velocity'", 'too large']),
    ({'insertion': {'pich': 0.002}}, ['unknown', 'insertion.pich']),
])
def test_invalid_configuration_is_refused_naming_the_parameter(params, words):
    with pytest.raises(ConfigError) as err:
        bus_config.load(params)
    for word in words:
        assert word in str(err.value)
