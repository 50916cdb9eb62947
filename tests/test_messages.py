"""Every interface type imports and round-trips through rclpy.serialization."""
import importlib
import math
from pathlib import Path
import random

import pytest
from rclpy.serialization import deserialize_message, serialize_message

PKG = 'needle_steering_msgs'
SRC = Path(__file__).resolve().parents[1] / 'src' / PKG
MSGS = sorted(p.stem for p in (SRC / 'msg').glob('*.msg'))
ACTIONS = sorted(p.stem for p in (SRC / 'action').glob('*.action'))


def message_classes():
    out = [importlib.import_module(f'{PKG}.msg').__dict__[m] for m in MSGS]
    for a in ACTIONS:
        cls = getattr(importlib.import_module(f'{PKG}.action'), a)
        out += [cls.Goal, cls.Result, cls.Feedback]
    return out


def fill(msg, rng):
    """Set every field of ``msg`` to a non-default value, recursively."""
    for name, kind in msg.get_fields_and_field_types().items():
        value = getattr(msg, name)
        if kind in ('double', 'float'):
            setattr(msg, name, rng.uniform(-1, 1))
        elif kind.startswith('double[') or kind.startswith('float['):
            setattr(msg, name, [rng.uniform(-1, 1) for _ in range(len(value))])
        elif kind == 'boolean':
            setattr(msg, name, True)
        elif kind in ('uint8', 'uint32', 'int32', 'uint64', 'int64', 'uint16', 'int16', 'int8'):
            setattr(msg, name, rng.randint(1, 100))
        elif kind == 'string':
            setattr(msg, name, f'text {rng.random():.3f}')
        elif kind.startswith('sequence<'):
            elem_cls = _sequence_element(msg, name)
            setattr(msg, name, [fill(elem_cls(), rng) for _ in range(3)])
        elif hasattr(value, 'get_fields_and_field_types'):
            fill(value, rng)
        else:
            raise AssertionError(f'field {name} of unhandled type {kind}')
    return msg


def _sequence_element(msg, name):
    # e.g. sequence<needle_steering_msgs/TrajectoryPoint>
    kind = msg.get_fields_and_field_types()[name]
    pkg, typ = kind[len('sequence<'):-1].split('/')
    return getattr(importlib.import_module(f'{pkg}.msg'), typ)


def test_all_interfaces_found():
    assert {'TrackerSample', 'TipState', 'NeedleCommand', 'ControllerStatus'} <= set(MSGS)
    assert 'Steer' in ACTIONS


@pytest.mark.parametrize('cls', message_classes(), ids=lambda c: c.__name__)
def test_round_trip(cls):
    msg = fill(cls(), random.Random(cls.__name__))
    back = deserialize_message(serialize_message(msg), cls)
    assert back == msg
    assert back != cls()   # the filled message differs from the default one


def test_tip_state_covariance_is_6x6():
    from needle_steering_msgs.msg import TipState
    assert len(TipState().covariance) == 36
    assert all(c == 0 for c in TipState().covariance) and not math.isnan(TipState().theta)
