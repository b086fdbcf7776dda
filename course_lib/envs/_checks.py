"""Input checks shared by the course environments: bad actions fail loudly, never silently."""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

__all__ = ["ActionChecker", "check_action"]


def check_action(space: spaces.Box, action, env_name: str, rtol: float = 1e-6) -> np.ndarray:
    """Return ``action`` as a float64 array after checking shape, finiteness and bounds.

    Raises ``ValueError`` with a message that says what was expected: an agent that sends values
    outside the action space has a bug worth seeing. The one exception is float rounding: values
    beyond a bound by at most ``rtol`` of the range (a float32 policy output, say) are moved onto
    the bound; nothing further out is ever clipped.
    """
    try:
        a = np.asarray(action, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{env_name}: the action must be numeric with shape {space.shape}, got {action!r}.") from exc
    if a.shape != space.shape:
        if a.size == int(np.prod(space.shape)) and a.ndim <= 1 and a.size == 1:
            a = a.reshape(space.shape)  # a plain number for a one-dimensional action is fine
        else:
            raise ValueError(
                f"{env_name}: the action must have shape {space.shape}, got shape {a.shape}. "
                "Pass one value per actuator (for a vectorised env, index one env's action)."
            )
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{env_name}: the action contains NaN or inf ({a}); check the policy's output.")
    span = np.asarray(space.high, dtype=np.float64) - np.asarray(space.low, dtype=np.float64)
    tol = rtol * np.maximum(span, 1.0)
    if np.any(a < space.low - tol) or np.any(a > space.high + tol):
        raise ValueError(
            f"{env_name}: the action {a} is outside the action space [{space.low}, {space.high}]. "
            "Scale the policy output to the action space (SB3 agents do this themselves)."
        )
    return np.clip(a, space.low, space.high)  # removes only float32 rounding within tol


class ActionChecker:
    """:func:`check_action` for one space, with a fast path for the common case.

    A float array of the right shape whose every value lies within the bounds (the space's
    bounds being one number each and the action a vector, as in every course env) is returned as a float64 copy after
    one pass over its values; anything else (another type or shape, NaN, a value outside the
    bounds, within rounding or not) goes through :func:`check_action`, which returns the same
    array for the common case and raises or moves values onto a bound for the rest.
    """

    def __init__(self, space: spaces.Box, env_name: str, rtol: float = 1e-6):
        self.space, self.env_name, self.rtol = space, env_name, rtol
        self.shape = tuple(space.shape)
        low, high = np.asarray(space.low, dtype=np.float64), np.asarray(space.high, dtype=np.float64)
        uniform = low.ndim == 1 and low.size > 0 and np.all(low == low.flat[0]) and np.all(high == high.flat[0])
        self._bounds = (float(low.flat[0]), float(high.flat[0])) if uniform else None

    def __call__(self, action) -> np.ndarray:
        if self._bounds is not None and type(action) is np.ndarray and action.shape == self.shape and action.dtype.kind == "f":
            a = action.astype(np.float64)
            values = a.tolist()
            low, high = self._bounds
            total = sum(values)
            if low <= min(values) and max(values) <= high and total == total:  # total != total: a NaN
                return a
        return check_action(self.space, action, self.env_name, self.rtol)
