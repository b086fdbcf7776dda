"""Penalty functions for bound constraints ``xmin <= x <= xmax``.

All three work element-wise: ``x``, ``xmin`` and ``xmax`` may be scalars or arrays that
broadcast against each other, and the result has the broadcast shape (a Python ``float`` when
every input is a scalar). An infinite bound means "no constraint on that side".

=====================  ======================================================================
function               value per element
=====================  ======================================================================
exterior_penalty       ``"step"``: 1 outside the bounds, 0 inside (bounds included);
                       ``"quadratic"``: ``max(0, x - xmax)**2 + max(0, xmin - x)**2``
hyperbolic_penalty     ``sum_g (-lam*g + sqrt(lam**2 * g**2 + tau**2))`` over
                       ``g in (x - xmin, xmax - x)``; smooth, small inside, grows linearly
                       outside
barrier_penalty        inside: ``min(max_value, -curvature * ln((x - xmin)(xmax - x) / r**2))``
                       with ``r = (xmax - xmin) / 2``; ``max_value`` on or outside the bounds
=====================  ======================================================================
"""

from __future__ import annotations

import numpy as np

__all__ = ["exterior_penalty", "hyperbolic_penalty", "barrier_penalty", "EXTERIOR_METHODS"]

EXTERIOR_METHODS = ("step", "quadratic")


def _as_arrays(x, xmin, xmax):
    x, xmin, xmax = (np.asarray(v, dtype=float) for v in (x, xmin, xmax))
    if np.isnan(x).any():
        raise ValueError("penalty: x contains NaN; check the signal you pass in.")
    if np.isnan(xmin).any() or np.isnan(xmax).any():
        raise ValueError("penalty: a bound is NaN; use -inf/inf for 'no bound'.")
    if np.any(xmin > xmax):
        raise ValueError("penalty: xmin must not exceed xmax (got an empty interval).")
    return np.broadcast_arrays(x, xmin, xmax)


def _out(value: np.ndarray, *inputs):
    """Return a float for all-scalar inputs, an array otherwise."""
    if all(np.ndim(v) == 0 for v in inputs):
        return float(value)
    return value


def exterior_penalty(x, xmin, xmax, method: str = "step"):
    """Penalty that is zero inside the bounds and positive outside.

    Parameters
    ----------
    x, xmin, xmax : float or array_like
        Value(s) and their lower and upper bounds (broadcast together).
    method : {"step", "quadratic"}
        ``"step"`` counts violations (1 per violated element); ``"quadratic"`` squares the
        distance to the violated bound.
    """
    if method not in EXTERIOR_METHODS:
        raise ValueError(f"exterior_penalty: method must be one of {EXTERIOR_METHODS}, got {method!r}.")
    if type(x) is float and type(xmin) is float and type(xmax) is float and xmin <= xmax:  # fast path
        if x != x:
            raise ValueError("penalty: x contains NaN; check the signal you pass in.")
        if method == "step":
            return 1.0 if (x < xmin or x > xmax) else 0.0
        return (x - xmax) ** 2 if x > xmax else ((xmin - x) ** 2 if x < xmin else 0.0)
    xa, lo, hi = _as_arrays(x, xmin, xmax)
    if method == "step":
        value = ((xa < lo) | (xa > hi)).astype(float)
    else:
        with np.errstate(invalid="ignore"):
            above = np.where(np.isposinf(hi), 0.0, np.maximum(0.0, xa - hi))
            below = np.where(np.isneginf(lo), 0.0, np.maximum(0.0, lo - xa))
        value = above**2 + below**2
    return _out(value, x, xmin, xmax)


def _hyperbolic_term(g: np.ndarray, lam: float, tau: float) -> np.ndarray:
    """``-lam*g + sqrt(lam^2 g^2 + tau^2)`` computed without cancellation for large g > 0."""
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        root = np.sqrt(lam**2 * g**2 + tau**2)
        positive = tau**2 / (lam * g + root)  # same value, stable for g >= 0 (and 0 at g=inf)
        negative = -lam * g + root  # g = -inf gives inf - inf: handled below
    negative = np.where(np.isneginf(g), np.inf, negative)
    return np.where(g >= 0, np.where(np.isposinf(g), 0.0, positive), negative)


def hyperbolic_penalty(x, xmin, xmax, lam: float = 1.0, tau: float = 0.1):
    """Smooth hyperbolic penalty (Xavier's hyperbolic penalty method).

    Parameters
    ----------
    x, xmin, xmax : float or array_like
        Value(s) and bounds.
    lam : float, default 1
        Slope of the penalty far outside the bounds (``> 0``).
    tau : float, default 0.1
        Smoothing: the penalty at a bound is about ``tau`` (``> 0``).
    """
    if lam <= 0 or tau <= 0:
        raise ValueError("hyperbolic_penalty: lam and tau must be positive.")
    xa, lo, hi = _as_arrays(x, xmin, xmax)
    value = _hyperbolic_term(xa - lo, lam, tau) + _hyperbolic_term(hi - xa, lam, tau)
    return _out(value, x, xmin, xmax)


def barrier_penalty(x, xmin, xmax, max_value: float = 1.0, curvature: float = 0.1):
    """Logarithmic barrier penalty, zero at the middle of the bounds.

    Parameters
    ----------
    x, xmin, xmax : float or array_like
        Value(s) and bounds.
    max_value : float, default 1
        Value on and outside the bounds, and the cap inside them (``> 0``).
    curvature : float, default 0.1
        Steepness of the barrier (``> 0``).

    Notes
    -----
    With both bounds finite this is the formula in the module table; it is never negative.
    With one bound infinite only the finite side contributes, with the distance measured in
    the units of ``x`` (``r = 1``), and the result is limited to ``[0, max_value]``. With both
    bounds infinite the penalty is 0.
    """
    if max_value <= 0 or curvature <= 0:
        raise ValueError("barrier_penalty: max_value and curvature must be positive.")
    xa, lo, hi = _as_arrays(x, xmin, xmax)
    lo_finite, hi_finite = np.isfinite(lo), np.isfinite(hi)
    with np.errstate(invalid="ignore", divide="ignore"):
        r = np.where(lo_finite & hi_finite, (hi - lo) / 2.0, 1.0)
        d_lo = np.where(lo_finite, (xa - lo) / r, 1.0)
        d_hi = np.where(hi_finite, (hi - xa) / r, 1.0)
        inside = (d_lo > 0) & (d_hi > 0)
        barrier = -curvature * np.log(np.where(inside, d_lo * d_hi, 1.0))
    value = np.where(inside, np.clip(barrier, 0.0, max_value), max_value) + 0.0  # + 0.0: no -0.0
    return _out(value, x, xmin, xmax)
