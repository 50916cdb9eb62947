"""Declare a node's parameters from its :class:`Param` list and read them validated."""
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException

from .param_spec import ConfigError, Param, validate


def _descriptor(p: Param) -> ParameterDescriptor:
    d = ParameterDescriptor(description=p.text(), read_only=True)
    if isinstance(p.default, bool) or (p.min is None and p.max is None):
        return d
    lo = -1e300 if p.min is None else p.min
    hi = 1e300 if p.max is None else p.max
    if isinstance(p.default, int):
        d.integer_range = [IntegerRange(from_value=int(max(lo, -2**62)),
                                        to_value=int(min(hi, 2**62)), step=0)]
    else:
        d.floating_point_range = [FloatingPointRange(from_value=float(lo), to_value=float(hi),
                                                     step=0.0)]
    return d


def declare(node, spec) -> dict:
    """
    Declare every parameter of ``spec`` on ``node``; return the validated values.

    Raises :class:`ConfigError` naming the parameter for a value of the wrong
    type or out of range, whether ROS or :func:`validate` catches it.
    """
    for p in spec:
        try:
            node.declare_parameter(p.name, p.default, _descriptor(p))
        except InvalidParameterTypeException as exc:
            raise ConfigError(f"parameter '{p.name}': wrong type ({exc}); "
                              f'default is {p.default!r}') from None
        except InvalidParameterValueException as exc:
            raise ConfigError(f"parameter '{p.name}' out of range: {exc}; {p.text()}") from None
    return validate(spec, {p.name: node.get_parameter(p.name).value for p in spec})
