"""SI units <-> drive units (encoder counts, counts/s, counts/s^2) of one axis."""
from dataclasses import dataclass
import math


@dataclass(frozen=True)
class AxisScaling:
    """Linear map between an axis in SI (m or rad) and its motor encoder counts."""

    counts_per_unit: float

    @classmethod
    def lead_screw(cls, pitch: float, counts_per_rev: int, gear_ratio: float) -> 'AxisScaling':
        """
        Carriage on a lead screw.

        ``pitch`` m per screw rev, ``gear_ratio`` motor revs per screw rev.
        """
        return cls(counts_per_rev * gear_ratio / pitch)

    @classmethod
    def rotary(cls, counts_per_rev: int, gear_ratio: float) -> 'AxisScaling':
        """Rotating collet: ``gear_ratio`` motor revs per collet rev."""
        return cls(counts_per_rev * gear_ratio / (2 * math.pi))

    def to_counts(self, value: float) -> int:
        """SI position, velocity or acceleration -> nearest whole counts (, /s, /s^2)."""
        return round(value * self.counts_per_unit)

    def to_si(self, counts: float) -> float:
        """Convert counts (, /s, /s^2) to SI."""
        return counts / self.counts_per_unit
