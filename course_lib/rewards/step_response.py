"""A step-response requirement as data, and the time-varying bounds it implies.

The parameters mirror those of a "Check Step Response Characteristics" verification block.
All percentages are percent of the step range ``final_value - initial_value``; all times
after ``step_time`` are measured from the step.

For a step up (``initial_value <= final_value``) the signal must stay

========================  ===================================  ================================
time since the step       lower bound                          upper bound
========================  ===================================  ================================
``[0, rise_time]``        undershoot limit                     overshoot limit
``[rise_time, settling]`` ``percent_rise`` of the step         overshoot limit
``[settling, ...)``       final value - ``percent_settling``   final value + ``percent_settling``
========================  ===================================  ================================

and the mirror image for a step down. Before ``step_time`` the signal is unconstrained. Where
two segments meet (at ``rise_time`` and ``settling_time``) both apply and the larger amplitude
is taken for each bound, as the generated code of the original does.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

__all__ = ["StepResponseSpec", "StepResponseMetrics", "segment_bound"]


def segment_bound(segments, t: float, empty: float) -> float:
    """Largest amplitude among the segments whose time interval contains ``t``.

    ``segments`` is a sequence of ``((t_start, t_end), (a_start, a_end))``; inside a segment
    the amplitude is interpolated linearly. ``empty`` is returned when no segment contains ``t``.
    """
    values = []
    for (t0, t1), (a0, a1) in segments:
        if t0 <= t <= t1:
            values.append(a0 if t1 == t0 else a0 + (a1 - a0) * (t - t0) / (t1 - t0))
    return max(values) if values else empty


@dataclass(frozen=True)
class StepResponseMetrics:
    """Measured characteristics of a sampled step response (percentages of the step range)."""

    rise_time: float  # first time the response reaches percent_rise of the step (s, from step)
    settling_time: float  # last time the response is outside the settling band (s, from step)
    overshoot: float  # percent beyond the final value
    undershoot: float  # percent in the wrong direction, beyond the initial value
    final_value: float  # last sample
    meets_requirement: bool  # every sample inside the bound envelope

    def as_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class StepResponseSpec:
    """Step-response requirement (the verification block's parameters).

    Attributes
    ----------
    initial_value, final_value : float
        Signal value before and long after the step.
    step_time : float
        Time of the step (s).
    rise_time : float
        Time after the step by which the signal must have covered ``percent_rise`` (s).
    percent_rise : float
        Part of the step to cover by ``rise_time`` (% of the step range).
    settling_time : float
        Time after the step from which the signal stays in the settling band (s).
    percent_settling : float
        Half-width of the settling band around ``final_value`` (% of the step range).
    percent_overshoot : float
        Largest allowed excursion beyond ``final_value`` (% of the step range).
    percent_undershoot : float
        Largest allowed excursion in the wrong direction from ``initial_value`` (%).
    """

    initial_value: float = 0.0
    final_value: float = 1.0
    step_time: float = 0.0
    rise_time: float = 5.0
    percent_rise: float = 80.0
    settling_time: float = 7.0
    percent_settling: float = 2.0
    percent_overshoot: float = 10.0
    percent_undershoot: float = 1.0

    def __post_init__(self):
        for name, value in asdict(self).items():
            if not math.isfinite(value):
                raise ValueError(f"StepResponseSpec.{name} must be finite, got {value}.")
        if self.initial_value == self.final_value:
            raise ValueError("StepResponseSpec: initial_value and final_value must differ.")
        if not 0 < self.rise_time < self.settling_time:
            raise ValueError("StepResponseSpec: need 0 < rise_time < settling_time.")
        if not 0 < self.percent_rise <= 100:
            raise ValueError("StepResponseSpec: percent_rise must be in (0, 100].")
        for name in ("percent_settling", "percent_overshoot", "percent_undershoot"):
            if getattr(self, name) < 0:
                raise ValueError(f"StepResponseSpec.{name} must be >= 0.")

    # ----------------------------------------------------------------- derived levels
    @property
    def step_range(self) -> float:
        return self.final_value - self.initial_value

    @property
    def is_step_up(self) -> bool:
        return self.initial_value <= self.final_value

    def levels(self) -> dict[str, float]:
        """The five amplitudes the bounds are built from, named as in the generated code."""
        x0, dx = self.initial_value, self.step_range
        return {
            "min_rise": x0 + dx * self.percent_rise / 100,
            "max_settling": x0 + dx * (1 + self.percent_settling / 100),
            "min_settling": x0 + dx * (1 - self.percent_settling / 100),
            "max_overshoot": x0 + dx * (1 + self.percent_overshoot / 100),
            "min_undershoot": x0 - dx * self.percent_undershoot / 100,
        }

    def segments(self, t: float):
        """Upper and lower bound segments active at time ``t`` (``((t0, t1), (a0, a1))`` lists)."""
        lv = self.levels()
        ts, tr, tset = self.step_time, self.step_time + self.rise_time, self.step_time + self.settling_time
        t_end = max(tset + 1.0, t + 1.0)  # the last segment always reaches past t
        overshoot_side = [
            ((ts, tset), (lv["max_overshoot"],) * 2),
            ((tset, t_end), (lv["max_settling"],) * 2),
        ]
        rise_side = [
            ((ts, tr), (lv["min_undershoot"],) * 2),
            ((tr, tset), (lv["min_rise"],) * 2),
            ((tset, t_end), (lv["min_settling"],) * 2),
        ]
        if self.is_step_up:
            return overshoot_side, rise_side  # (upper, lower)
        return rise_side, overshoot_side

    def bounds(self, t: float) -> tuple[float, float]:
        """``(xmin, xmax)`` at time ``t``; ``(-inf, inf)`` before the step."""
        t = float(t)
        if not t >= self.step_time:
            return -math.inf, math.inf
        upper, lower = self.segments(t)
        return segment_bound(lower, t, -math.inf), segment_bound(upper, t, math.inf)

    def envelope(self, t) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds sampled at the times ``t`` (arrays)."""
        pairs = np.array([self.bounds(ti) for ti in np.atleast_1d(t)], dtype=float)
        return pairs[:, 0], pairs[:, 1]

    # ----------------------------------------------------------------- checking a response
    def check(self, t, y) -> bool:
        """True when every sample ``y[k]`` lies inside the bounds at ``t[k]``."""
        lo, hi = self.envelope(t)
        y = np.asarray(y, dtype=float)
        return bool(np.all((y >= lo) & (y <= hi)))

    def metrics(self, t, y) -> StepResponseMetrics:
        """Rise time, settling time, overshoot and undershoot of a sampled response."""
        t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
        if t.shape != y.shape or t.ndim != 1 or t.size == 0:
            raise ValueError("metrics: t and y must be 1-D arrays of the same, non-zero length.")
        after = t >= self.step_time
        ta, ya = t[after] - self.step_time, y[after]
        x0, dx = self.initial_value, self.step_range
        progress = (ya - x0) / dx  # 0 at the initial value, 1 at the final value
        reached = np.nonzero(progress >= self.percent_rise / 100)[0]
        rise = float(ta[reached[0]]) if reached.size else math.inf
        outside = np.nonzero(np.abs(progress - 1) > self.percent_settling / 100)[0]
        if outside.size == 0:
            settling = 0.0
        elif outside[-1] == ta.size - 1:
            settling = math.inf  # still outside the band at the end
        else:
            settling = float(ta[outside[-1] + 1])
        return StepResponseMetrics(
            rise_time=rise,
            settling_time=settling,
            overshoot=float(max(0.0, (progress.max() - 1) * 100)) if ya.size else 0.0,
            undershoot=float(max(0.0, -progress.min() * 100)) if ya.size else 0.0,
            final_value=float(y[-1]),
            meets_requirement=self.check(t, y),
        )
