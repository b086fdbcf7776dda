"""Input checks shared by the course environments: bad actions and bad constructor keywords fail
loudly, with one line that names what is wrong and what is accepted, never silently."""

from __future__ import annotations

import math
import numbers

import numpy as np
from gymnasium import spaces

__all__ = [
    "ActionChecker",
    "bool_keyword",
    "check_action",
    "choice_keyword",
    "int_keyword",
    "real_keyword",
    "real_pair_keyword",
]


# ---------------------------------------------------------------------------------------------
# Constructor keywords
# ---------------------------------------------------------------------------------------------


def _shown(value) -> str:
    """``value`` on one line, for an error message (NumPy wraps long arrays over several)."""
    if isinstance(value, np.ndarray):
        return np.array2string(value, max_line_width=1_000_000, separator=", ", threshold=50)
    return " ".join(repr(value).split())


def _given(value) -> str:
    """``value`` as an error message shows it: on one line and, for what is not a plain number, with its type."""
    if type(value) in (int, float):
        return repr(value)
    return f"{_shown(value)} ({type(value).__name__})"


def _is_bool(value) -> bool:
    return isinstance(value, bool | np.bool_)


def _is_real(value) -> bool:
    """A real number: a Python or NumPy int or float, not a bool (``True`` is an int to Python)."""
    return isinstance(value, numbers.Real) and not _is_bool(value)


def bool_keyword(env_name: str, name: str, value) -> bool:
    """``value`` of the keyword ``name`` as a bool; it must be ``True`` or ``False`` (a ``bool`` or
    ``np.bool_``): anything else, ``"no"`` or ``0`` among them, raises ``TypeError``."""
    if not _is_bool(value):
        raise TypeError(f"{env_name}: {name} must be True or False, got {_given(value)}.")
    return bool(value)


def _range_text(low, high, low_open: bool, high_open: bool) -> str:
    if low is not None and high is not None:
        return f" in {'(' if low_open else '['}{low}, {high}{')' if high_open else ']'}"
    if low is not None:
        return f" {'>' if low_open else '>='} {low}"
    if high is not None:
        return f" {'<' if high_open else '<='} {high}"
    return ""


def real_keyword(
    env_name: str,
    name: str,
    value,
    low: float | None = None,
    high: float | None = None,
    *,
    low_open: bool = False,
    high_open: bool = False,
    unit: str = "",
    note: str = "",
) -> float:
    """``value`` of the keyword ``name`` as a float; it must be a finite real number (a Python or
    NumPy int or float, not a bool, a string or a complex number: ``TypeError``), within
    ``[low, high]`` where they are given (``low_open``/``high_open``: the bound itself excluded),
    else ``ValueError``. ``unit`` and ``note`` complete the message (``"m"``, ``"a standard
    deviation"``)."""
    accepted = f"a finite real number{_range_text(low, high, low_open, high_open)}{f' {unit}' if unit else ''}"
    if note:
        accepted += f" ({note})"
    if not _is_real(value):
        raise TypeError(f"{env_name}: {name} must be {accepted}, got {_given(value)}.")
    number = float(value)
    if not math.isfinite(number):
        raise ValueError(f"{env_name}: {name} must be {accepted}, got {_given(value)}.")
    too_low = low is not None and (number <= low if low_open else number < low)
    too_high = high is not None and (number >= high if high_open else number > high)
    if too_low or too_high:
        raise ValueError(f"{env_name}: {name} must be {accepted}, got {_given(value)}.")
    return number


def real_pair_keyword(env_name: str, name: str, value, low: float | None = None, *, low_open: bool = False, note: str = ""):
    """``value`` of the keyword ``name`` as ``(a, b)`` floats with ``a <= b``: two finite real
    numbers (a tuple, list or 1-D array of two), each checked as :func:`real_keyword` checks one
    against ``low``; ``TypeError`` for anything but a pair of real numbers, ``ValueError`` for
    values out of range or ``a > b``."""
    accepted = f"(low, high): two finite real numbers{_range_text(low, None, low_open, False)} with low <= high"
    if note:
        accepted += f" ({note})"
    vector = isinstance(value, tuple | list) or (isinstance(value, np.ndarray) and value.ndim == 1)
    if not vector or len(value) != 2 or not all(map(_is_real, value)):
        raise TypeError(f"{env_name}: {name} must be {accepted}, got {_given(value)}.")
    pair = (float(value[0]), float(value[1]))
    fine = all(math.isfinite(v) for v in pair) and pair[0] <= pair[1]
    if low is not None:
        fine = fine and (pair[0] > low if low_open else pair[0] >= low)
    if not fine:
        raise ValueError(f"{env_name}: {name} must be {accepted}, got {_given(value)}.")
    return pair


def int_keyword(env_name: str, name: str, value, low: int | None = None, *, unit: str = "") -> int:
    """``value`` of the keyword ``name`` as an int; it must be a whole number (a Python or NumPy
    int, not a bool or a float: ``TypeError``) and at least ``low`` where given (``ValueError``)."""
    accepted = f"a whole number{_range_text(low, None, False, False)}{f' {unit}' if unit else ''}"
    if not isinstance(value, numbers.Integral) or _is_bool(value):
        raise TypeError(f"{env_name}: {name} must be {accepted}, got {_given(value)}.")
    if low is not None and value < low:
        raise ValueError(f"{env_name}: {name} must be {accepted}, got {_given(value)}.")
    return int(value)


def choice_keyword(env_name: str, name: str, value, choices: tuple[str, ...]) -> str:
    """``value`` of the keyword ``name``, one of the strings ``choices``: anything but a string
    raises ``TypeError``, a string not among them ``ValueError`` (the message lists them)."""
    accepted = f"one of {', '.join(map(repr, choices))}"
    if not isinstance(value, str):
        raise TypeError(f"{env_name}: {name} must be {accepted}, got {_given(value)}.")
    if value not in choices:
        raise ValueError(f"{env_name}: {name} must be {accepted}, got {value!r}.")
    return value


# ---------------------------------------------------------------------------------------------
# Actions
# ---------------------------------------------------------------------------------------------


def _number_kind(values: np.ndarray) -> str:
    """``"real"`` for ints and floats (an object array of them too), ``"complex"`` where any value
    is complex, ``"other"`` for the rest (booleans, strings, ...)."""
    kind = values.dtype.kind
    if kind in "iuf":
        return "real"
    if kind == "c":
        return "complex"
    if kind != "O":
        return "other"
    items = values.ravel().tolist()
    if any(isinstance(x, numbers.Complex) and not isinstance(x, numbers.Real) for x in items):
        return "complex"
    return "real" if all(_is_real(x) for x in items) else "other"


def check_action(space: spaces.Box, action, env_name: str, rtol: float = 1e-6) -> np.ndarray:
    """Return ``action`` as a float64 array after checking type, shape, finiteness and bounds.

    Raises ``ValueError`` with a message that says what was expected: an agent that sends values
    outside the action space has a bug worth seeing. The action must be real numbers (ints or
    floats): complex numbers (whose imaginary part a float conversion would drop), booleans and
    strings are refused. The one exception is float rounding: values beyond a bound by at most
    ``rtol`` of the range (a float32 policy output, say) are moved onto the bound; nothing
    further out is ever clipped.
    """
    try:
        given = np.asarray(action)
    except (TypeError, ValueError) as exc:  # ragged nested lists, say
        raise ValueError(f"{env_name}: the action must be numeric with shape {space.shape}, got {_shown(action)}.") from exc
    kind = _number_kind(given)
    if kind == "complex":
        raise ValueError(
            f"{env_name}: the action must be real numbers, got complex values {_shown(action)}; check the policy's output."
        )
    if kind != "real":
        raise ValueError(
            f"{env_name}: the action must be numeric (ints or floats) with shape {space.shape}, got {_shown(action)}."
        )
    a = given.astype(np.float64)
    if a.shape != space.shape:
        if a.size == int(np.prod(space.shape)) and a.ndim <= 1 and a.size == 1:
            a = a.reshape(space.shape)  # a plain number for a one-dimensional action is fine
        else:
            raise ValueError(
                f"{env_name}: the action must have shape {space.shape}, got shape {a.shape}. "
                "Pass one value per actuator (for a vectorised env, index one env's action)."
            )
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{env_name}: the action contains NaN or inf ({_shown(a)}); check the policy's output.")
    span = np.asarray(space.high, dtype=np.float64) - np.asarray(space.low, dtype=np.float64)
    tol = rtol * np.maximum(span, 1.0)
    if np.any(a < space.low - tol) or np.any(a > space.high + tol):
        raise ValueError(
            f"{env_name}: the action {_shown(a)} is outside the action space [{_shown(space.low)}, {_shown(space.high)}]. "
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
