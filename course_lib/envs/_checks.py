"""Input checks shared by the course environments: bad actions fail loudly, never silently."""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

__all__ = ["check_action"]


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
