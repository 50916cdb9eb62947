"""The aurora.* parameters: their checks, and the emulator's parts built from them."""
from needle_common.param_spec import ConfigError, validate
import numpy as np
import pytest
from sim_plant import aurora_setup
from sim_plant.parameters import SPEC


def params(**changes):
    return validate(SPEC, {f"aurora.{k.replace('__', '.')}": v for k, v in changes.items()})


def test_defaults_build_an_emulator_a_field_generator_and_no_fault():
    p = params()
    emu = aurora_setup.emulator(p)
    assert emu.handles == (0x0A, 0x0B) and emu.reply_formats == {'TX', 'BX'}
    g = aurora_setup.field_generator(p)
    assert np.allclose(g.position, p['aurora.field_generator.position'])
    assert aurora_setup.fault(p) is None


@pytest.mark.parametrize('formats, expected', [('tx', {'TX'}), ('bx', {'BX'})])
def test_reply_formats(formats, expected):
    assert aurora_setup.emulator(params(reply_formats=formats)).reply_formats == expected


@pytest.mark.parametrize('coil, handles', [('tip', (12,)), ('target', (13,)), ('both', ())])
def test_the_fault_of_the_parameters_hits_the_coil_named(coil, handles):
    p = params(tip_handle=12, target_handle=13, fault__kind='coil_missing', fault__coil=coil,
               fault__duration=0.7)
    fault = aurora_setup.fault(p)
    assert (fault.kind, fault.duration, fault.handles) == ('coil_missing', 0.7, handles)


def test_fault_options_pass_through():
    fault = aurora_setup.fault(params(fault__kind='slow_replies', fault__delay=1.5,
                                      fault__crc_fraction=0.2, fault__same_data=True))
    assert (fault.delay, fault.fraction, fault.same_data) == (1.5, 0.2, True)


@pytest.mark.parametrize('name, value', [
    ('device', 'relative/aurora'), ('device', '/no/such/folder/aurora'),
    ('target_axis', [0.0, 0.0, 0.0]), ('field_generator__rpy', [0.0, 1.0]),
    ('coil_axis', 'w'), ('fault__kind', 'meltdown'), ('tip_handle', 256),
    ('fault__crc_fraction', 1.5)])
def test_bad_values_are_refused(name, value):
    with pytest.raises(ConfigError, match=name.replace('__', '.')):
        params(**{name: value})


def test_a_device_path_must_not_be_a_file(tmp_path):
    (tmp_path / 'aurora').write_text('')
    with pytest.raises(ConfigError, match='not a symlink'):
        params(device=str(tmp_path / 'aurora'))
    params(device=str(tmp_path / 'link'))
