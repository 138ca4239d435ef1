"""The push F_d(t) the end effector applies to the surface: force steps, then a slow sine.

The arm experiment's force law (the paper's Fig. 7 protocol carried over to a task-space
force), repeated every :attr:`PushProfile.window`: F_d steps through ``step_levels``
(``step_duration`` each), then follows

    F_d = sine_offset - sine_amplitude cos(2 pi f (t - t_sine))

for ``sine_duration`` (continuous with a last step at sine_offset - sine_amplitude). A constant
push of F newtons is ``step_levels = (F,)`` with ``sine_duration = 0``. One scalar function,
:meth:`PushProfile.at`, is what the offline runner and the outer loop node both evaluate at
t_k = k T, so that their pushes are the same bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

from mrfob_control.core.validation import quantity, validate_fields

__all__ = ['PushProfile']


@dataclass(frozen=True)
class PushProfile:
    """F_d(t) [N] (pushing into the surface): steps, then a sine, repeated (module doc)."""

    step_levels: tuple[float, ...] = (5.0, 11.0, 5.0)  # F_d of each step [N], >= 0
    step_duration: float = quantity(2.0, 's', 'length of each force step', gt=0.0)
    sine_offset: float = quantity(8.0, 'N', 'mean of the force sine', ge=0.0)
    sine_amplitude: float = quantity(3.0, 'N', 'amplitude of the force sine', ge=0.0)
    sine_frequency: float = quantity(0.5, 'Hz', 'frequency of the force sine', gt=0.0)
    sine_duration: float = quantity(4.0, 's', 'length of the sine (0: steps only)', ge=0.0)

    def __post_init__(self) -> None:
        """Validate (ValueError naming the field): finite numbers, step levels >= 0 N."""
        validate_fields(self)
        levels = tuple(self.step_levels)
        if not levels or any(not (isinstance(f, (int, float)) and math.isfinite(f) and f >= 0.0)
                             for f in levels):
            msg = f'step_levels must be finite forces >= 0 N, got {self.step_levels}'
            raise ValueError(msg)
        object.__setattr__(self, 'step_levels', tuple(float(f) for f in levels))

    @property
    def window(self) -> float:
        """Length of one repetition: the steps and the sine [s]."""
        return len(self.step_levels) * self.step_duration + self.sine_duration

    def at(self, t: float) -> float:
        """Return F_d [N] at time t [s] >= 0."""
        local = math.fmod(float(t), self.window)
        steps = len(self.step_levels) * self.step_duration
        if local < steps:
            i = min(int(local // self.step_duration), len(self.step_levels) - 1)
            return self.step_levels[i]
        return self.sine_offset - self.sine_amplitude * math.cos(
            2.0 * math.pi * self.sine_frequency * (local - steps))
