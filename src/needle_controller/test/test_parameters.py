"""
Controller parameters.

The YAML matches SPEC; cross-parameter rules; bound warning; set_measured.
"""
import math
from pathlib import Path

from needle_common.param_spec import ConfigError, validate
from needle_controller.controller import Controller
from needle_controller.laws import SlidingModeLaw
from needle_controller.parameters import bound_warning, check_rules, SPEC
from needle_controller.termination import Stop, StopCriteria
import numpy as np
import pytest
import yaml

CONFIG = Path(__file__).resolve().parents[3] / 'config' / 'needle_controller.yaml'


def test_config_file_in_sync_with_spec():
    values = yaml.safe_load(CONFIG.read_text())['needle_controller']['ros__parameters']
    assert set(values) == {p.name for p in SPEC}
    for p in SPEC:
        assert values[p.name] == pytest.approx(p.default) if isinstance(p.default, float) \
            else values[p.name] == p.default, p.name
    check_rules(validate(SPEC, values))


def defaults(**changes):
    return validate(SPEC, changes)


@pytest.mark.parametrize('changes, words', [
    ({'alpha': 5.0}, ["'alpha'", "'theta_max'", 'alpha < theta_max']),
    ({'lambda2': 40.0}, ["'lambda2'", "'rate'", "'epsilon'", 'lambda2 / rate / epsilon < 2']),
    ({'rate': 15.0}, ["'rate'", 'lambda2 / rate / epsilon < 2']),
    ({'u1_max': 0.05, 'rate': 40.0}, ["'u1_max'", 'law (22)']),
])
def test_cross_parameter_rules_are_named(changes, words):
    with pytest.raises(ConfigError) as err:
        check_rules(defaults(**changes))
    for w in words:
        assert w in str(err.value)


def test_sign_law_has_no_layer_rule_and_alpha_must_be_positive():
    check_rules(defaults(law='sign', lambda2=40.0, u1_max=0.0005))
    with pytest.raises(ConfigError, match="'alpha'"):
        validate(SPEC, {'alpha': 0.0})


def test_bound_warning():
    assert bound_warning(0.005, 2 * math.pi, 7.8125) is None
    text = bound_warning(0.005, 0.03, 7.8125)
    assert 'lambda2/lambda1 = 6 rad/m <= k = 7.812' in text and '(14)' in text


def test_set_measured_replaces_the_integration_over_the_interval():
    c = Controller(SlidingModeLaw(0.005, 1.0), StopCriteria(depth_limit=0.010))
    e = np.array([0.0, -0.01, 0.05])
    c.update(0.0, e)
    # measured at t = 1 s (integration would give 0.005 more)
    c.set_measured(0.004, 0.25)
    u1, _ = c.update(1.0, e)
    assert c.depth == 0.004 and c.state.theta == 0.25 and u1 == 0.005
    c.set_measured(0.010, 0.25)             # the depth limit on the measured depth
    assert c.update(1.5, e) == (0.0, 0.0) and c.reason == Stop.DEPTH_LIMIT
    c2 = Controller(SlidingModeLaw(0.005, 1.0))   # without measurements: integrated as before
    c2.update(0.0, e)
    c2.update(1.0, e)
    assert c2.depth == pytest.approx(0.005)
