"""
Parameter specifications and their validation, without ROS.

A node lists its parameters as :class:`Param` entries; :func:`validate` checks
values against them and raises :class:`ConfigError` naming the parameter and
the bad value. ``ros_params.declare`` turns the same list into ROS parameter
declarations with descriptors and ranges.
"""
from dataclasses import dataclass, field
import math
from typing import Any, Callable, Optional, Sequence


class ConfigError(ValueError):
    """A parameter value the node cannot run with."""


@dataclass(frozen=True)
class Param:
    """One parameter: name (dots for nesting), default, meaning, unit and range."""

    name: str
    default: Any
    description: str
    unit: str = ''
    min: Optional[float] = None  # noqa: A003 (the field and keyword every SPEC uses: min=...)
    max: Optional[float] = None  # noqa: A003 (likewise max=...)
    min_exclusive: bool = False
    choices: Sequence[Any] = field(default_factory=tuple)
    check: Optional[Callable[[Any], Optional[str]]] = None

    def text(self) -> str:
        """Return the description with unit and range, as ``ros2 param describe`` shows it."""
        parts = [self.description]
        if self.unit:
            parts.append(f'[{self.unit}]')
        if self.min is not None or self.max is not None:
            lo = '-inf' if self.min is None else repr(self.min)
            hi = 'inf' if self.max is None else repr(self.max)
            parts.append(f"range {'(' if self.min_exclusive else '['}{lo}, {hi}]")
        if self.choices:
            parts.append('one of ' + ', '.join(map(str, self.choices)))
        return ' '.join(parts)

    def problem(self, value: Any) -> Optional[str]:
        """Why ``value`` is not acceptable, or None."""
        if isinstance(self.default, bool):
            if not isinstance(value, bool):
                return 'must be true or false'
        elif isinstance(self.default, (int, float)) and not isinstance(self.default, bool):
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                return 'must be a number'
            if isinstance(self.default, int) and not isinstance(value, int):
                return 'must be an integer'
            if not math.isfinite(value):
                return 'must be finite'
            if self.min is not None and (value < self.min
                                         or (self.min_exclusive and value == self.min)):
                return f"must be {'>' if self.min_exclusive else '>='} {self.min}"
            if self.max is not None and value > self.max:
                return f'must be <= {self.max}'
        elif isinstance(self.default, str) and not isinstance(value, str):
            return 'must be a string'
        if self.choices and value not in self.choices:
            return 'must be one of ' + ', '.join(map(repr, self.choices))
        return self.check(value) if self.check else None


def validate(spec: Sequence[Param], values: dict) -> dict:
    """Check every value of ``spec`` in ``values`` (defaults fill gaps); return them all."""
    out = {}
    for p in spec:
        value = values.get(p.name, p.default)
        if isinstance(p.default, float) and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        why = p.problem(value)
        if why:
            raise ConfigError(f"parameter '{p.name}' = {value!r}: {why}")
        out[p.name] = value
    unknown = sorted(set(values) - {p.name for p in spec})
    if unknown:
        raise ConfigError(f"unknown parameter(s): {', '.join(unknown)}")
    return out
