"""Parameter validation names the parameter and the value."""
from needle_common.param_spec import ConfigError, Param, validate
import pytest

SPEC = [
    Param('lambda1', 0.005, 'insertion speed', 'm/s', min=0.0, min_exclusive=True),
    Param('rate', 100, 'command rate', 'Hz', min=1, max=1000),
    Param('law', 'boundary_layer', 'control law', choices=('sign', 'boundary_layer')),
    Param('enabled', True, 'on'),
]


def test_defaults_and_int_to_float():
    v = validate(SPEC, {'lambda1': 1})
    assert v == {'lambda1': 1.0, 'rate': 100, 'law': 'boundary_layer', 'enabled': True}
    assert isinstance(v['lambda1'], float)


@pytest.mark.parametrize('values, words', [
    ({'lambda1': -0.005}, ["'lambda1'", '-0.005', '> 0.0']),
    ({'lambda1': 0.0}, ["'lambda1'", '> 0.0']),
    ({'rate': 2000}, ["'rate'", '2000', '<= 1000']),
    ({'rate': 1.5}, ["'rate'", 'integer']),
    ({'law': 'magic'}, ["'law'", "'magic'", 'one of']),
    ({'enabled': 1}, ["'enabled'", 'true or false']),
    ({'lambda1': float('nan')}, ["'lambda1'", 'finite']),
    ({'typo': 1}, ['unknown', 'typo']),
])
def test_bad_values_are_named(values, words):
    with pytest.raises(ConfigError) as err:
        validate(SPEC, values)
    for w in words:
        assert w in str(err.value)


def test_text_shows_unit_and_range():
    assert SPEC[0].text() == 'insertion speed [m/s] range (0.0, inf]'
