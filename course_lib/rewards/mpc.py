"""Generate a reward function from a linear MPC-style specification.

A model predictive controller is tuned with a quadratic cost (how much each output error,
each manipulated variable and each move of a manipulated variable matter) and with bounds
(on the outputs, the manipulated variables and their moves). The same numbers describe what a
reinforcement-learning agent should achieve, so they can be turned into a one-step reward:

.. code-block:: text

    dy      = (ref_y  - y)       / output_scales      # scaled tracking error   (ny)
    dmv     = (ref_mv - mv)      / mv_scales          # scaled MV deviation     (nu)
    dmvrate = (mv     - last_mv) / mv_scales          # scaled MV move          (nu)

    cost    = sum((output_weights  * dy)      ** 2)   # "tracking"
            + sum((mv_weights      * dmv)     ** 2)   # "mv"
            + sum((mv_rate_weights * dmvrate) ** 2)   # "mv_rate"

    penalty = output_penalty_weight  * sum(exterior_penalty(y,            output_min,  output_max,  method))
            + mv_penalty_weight      * sum(exterior_penalty(mv,           mv_min,      mv_max,      method))
            + mv_rate_penalty_weight * sum(exterior_penalty(mv - last_mv, mv_rate_min, mv_rate_max, method))

    reward  = -(cost + penalty)

The reward is 0 at perfect tracking, with the manipulated variables at their references, no
move and every bound met; it is negative otherwise. The weights multiply the *scaled*
quantities before squaring, as in an MPC cost. Bounds are in engineering units and an
infinite bound means "no constraint on that side"; the rate bounds limit the move
``mv - last_mv`` per step.

:func:`generate_mpc_reward_function` returns a :class:`GeneratedMPCReward` holding both

* ``source``: a small, commented, self-contained Python module defining ``reward`` (and
  ``terms``) with the specification written out as literal lists, to print, save with
  :meth:`GeneratedMPCReward.save`, edit by hand and load back with
  :func:`~course_lib.rewards.generate.load_reward_function`;
* a callable (the object itself) computing the same numbers directly from the
  :class:`MPCSpec`.
"""

from __future__ import annotations

import datetime as _dt
import math
import pathlib
from dataclasses import dataclass

import numpy as np

from .generate import load_reward_function, save_source
from .penalties import EXTERIOR_METHODS, exterior_penalty

__all__ = ["TERM_NAMES", "GeneratedMPCReward", "MPCSpec", "generate_mpc_reward_function", "load_reward_function"]

#: Keys of :meth:`GeneratedMPCReward.terms`, in the order they are summed.
TERM_NAMES = ("tracking", "mv", "mv_rate", "output_penalty", "mv_penalty", "mv_rate_penalty")


def _spec_vector(name: str, value, n: int | None, default: float | None = None) -> tuple[float, ...]:
    """``value`` as a tuple of ``n`` floats (a scalar is repeated; ``None`` gives ``default``)."""
    if value is None:
        return (float(default),) * n
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0 and n is not None:
        arr = np.full(n, float(arr))
    if arr.ndim != 1:
        raise ValueError(f"MPCSpec: {name} must be a 1-D sequence of numbers, got shape {arr.shape}.")
    if n is not None and arr.size != n:
        what = "output" if name.startswith("output") else "manipulated variable"
        raise ValueError(f"MPCSpec: {name} has {arr.size} element(s) but there are {n} {what}s; give one value per {what}.")
    if np.isnan(arr).any():
        raise ValueError(f"MPCSpec: {name} contains NaN; use -inf/inf for 'no bound' or a number.")
    return tuple(float(v) for v in arr)


@dataclass(frozen=True)
class MPCSpec:
    """Weights, scale factors and bounds of a linear MPC-style reward.

    ``ny`` (number of outputs) is the length of ``output_weights`` and ``nu`` (number of
    manipulated variables, MVs) the length of ``mv_rate_weights``. Every other per-channel
    field takes one value per output / MV, or a scalar used for all of them; the fields are
    stored as tuples of floats.

    Attributes
    ----------
    output_weights : sequence of float (ny)
        Tracking weights on the scaled output errors (``>= 0``).
    mv_rate_weights : sequence of float (nu)
        Weights on the scaled MV moves ``mv - last_mv`` (``>= 0``).
    mv_weights : sequence of float (nu), default zeros
        Weights on the scaled deviation of the MVs from their references (``>= 0``).
    output_scales, mv_scales : sequence of float, default ones
        Scale factors (typical ranges, ``> 0``) dividing errors and moves before weighting.
    output_min, output_max : sequence of float (ny), default -inf / inf
        Output bounds.
    mv_min, mv_max : sequence of float (nu), default -inf / inf
        MV bounds.
    mv_rate_min, mv_rate_max : sequence of float (nu), default -inf / inf
        Bounds on the move ``mv - last_mv`` per step.
    output_penalty_weight, mv_penalty_weight, mv_rate_penalty_weight : float, default 1
        Weights of the three constraint penalties (``>= 0``).
    method : {"step", "quadratic"}, default "step"
        Exterior penalty: ``"step"`` adds 1 per violated bound, ``"quadratic"`` the squared
        distance to the bound (see :func:`~course_lib.rewards.penalties.exterior_penalty`).
    """

    output_weights: tuple[float, ...]
    mv_rate_weights: tuple[float, ...]
    mv_weights: tuple[float, ...] | None = None
    output_scales: tuple[float, ...] | None = None
    mv_scales: tuple[float, ...] | None = None
    output_min: tuple[float, ...] | None = None
    output_max: tuple[float, ...] | None = None
    mv_min: tuple[float, ...] | None = None
    mv_max: tuple[float, ...] | None = None
    mv_rate_min: tuple[float, ...] | None = None
    mv_rate_max: tuple[float, ...] | None = None
    output_penalty_weight: float = 1.0
    mv_penalty_weight: float = 1.0
    mv_rate_penalty_weight: float = 1.0
    method: str = "step"

    def __post_init__(self):
        def put(name, value):
            object.__setattr__(self, name, value)

        put("output_weights", _spec_vector("output_weights", self.output_weights, None))
        put("mv_rate_weights", _spec_vector("mv_rate_weights", self.mv_rate_weights, None))
        if self.ny == 0:
            raise ValueError("MPCSpec: output_weights is empty; give one weight per output.")
        if self.nu == 0:
            raise ValueError("MPCSpec: mv_rate_weights is empty; give one weight per manipulated variable.")
        ny, nu = self.ny, self.nu
        per_channel = {
            "mv_weights": (nu, 0.0),
            "output_scales": (ny, 1.0),
            "mv_scales": (nu, 1.0),
            "output_min": (ny, -math.inf),
            "output_max": (ny, math.inf),
            "mv_min": (nu, -math.inf),
            "mv_max": (nu, math.inf),
            "mv_rate_min": (nu, -math.inf),
            "mv_rate_max": (nu, math.inf),
        }
        for name, (n, default) in per_channel.items():
            put(name, _spec_vector(name, getattr(self, name), n, default))

        for name in ("output_weights", "mv_weights", "mv_rate_weights"):
            values = getattr(self, name)
            if not all(math.isfinite(v) and v >= 0 for v in values):
                raise ValueError(f"MPCSpec: {name} must be finite and non-negative, got {list(values)}.")
        for name in ("output_scales", "mv_scales"):
            values = getattr(self, name)
            if not all(math.isfinite(v) and v > 0 for v in values):
                raise ValueError(
                    f"MPCSpec: {name} must be finite and positive (typical ranges of the signals), got {list(values)}."
                )
        for prefix in ("output", "mv", "mv_rate"):
            lo, hi = getattr(self, f"{prefix}_min"), getattr(self, f"{prefix}_max")
            for i, (a, b) in enumerate(zip(lo, hi, strict=True)):
                if a > b:
                    raise ValueError(
                        f"MPCSpec: {prefix}_min[{i}] = {a} exceeds {prefix}_max[{i}] = {b}; swap them or widen the interval."
                    )
                if a == math.inf or b == -math.inf:
                    raise ValueError(
                        f"MPCSpec: {prefix}_min[{i}] = {a}, {prefix}_max[{i}] = {b} leaves no feasible "
                        "value; use -inf for 'no lower bound' and inf for 'no upper bound'."
                    )
        for name in ("output_penalty_weight", "mv_penalty_weight", "mv_rate_penalty_weight"):
            value = getattr(self, name)
            try:
                value = float(value)
            except (TypeError, ValueError):
                raise ValueError(f"MPCSpec: {name} must be a number, got {value!r}.") from None
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"MPCSpec: {name} must be finite and non-negative, got {value}.")
            put(name, value)
        if self.method not in EXTERIOR_METHODS:
            raise ValueError(f"MPCSpec: method must be one of {EXTERIOR_METHODS}, got {self.method!r}.")

    @property
    def ny(self) -> int:
        """Number of outputs."""
        return len(self.output_weights)

    @property
    def nu(self) -> int:
        """Number of manipulated variables."""
        return len(self.mv_rate_weights)


def _signal(name: str, value, n: int, what: str) -> np.ndarray:
    """Check one reward input: ``n`` finite numbers (a scalar is fine when ``n == 1``)."""
    arr = np.atleast_1d(np.asarray(value, dtype=float))
    if arr.shape != (n,):
        raise ValueError(f"reward: {name} must hold {n} value(s), one per {what}, got shape {arr.shape}.")
    if not np.isfinite(arr).all():
        raise ValueError(f"reward: {name} contains NaN or inf; check the signal you pass in.")
    return arr


def _format_list(values) -> str:
    """A tuple of floats as Python list source, with ``math.inf`` for infinite entries."""

    def one(v: float) -> str:
        if math.isinf(v):
            return "math.inf" if v > 0 else "-math.inf"
        return repr(float(v))

    return "[" + ", ".join(one(v) for v in values) + "]"


_TEMPLATE = '''"""Reward function generated from a linear MPC-style specification.

    dy      = (ref_y  - y)       / OUTPUT_SCALES      scaled tracking error  ({ny} output(s))
    dmv     = (ref_mv - mv)      / MV_SCALES          scaled MV deviation    ({nu} MV(s))
    dmvrate = (mv     - last_mv) / MV_SCALES          scaled MV move

    cost    = sum((OUTPUT_WEIGHTS * dy) ** 2) + sum((MV_WEIGHTS * dmv) ** 2)
              + sum((MV_RATE_WEIGHTS * dmvrate) ** 2)
    penalty = OUTPUT_PENALTY_WEIGHT  * sum(exterior_penalty(y, OUTPUT_MIN, OUTPUT_MAX, METHOD))
              + MV_PENALTY_WEIGHT      * sum(exterior_penalty(mv, MV_MIN, MV_MAX, METHOD))
              + MV_RATE_PENALTY_WEIGHT * sum(exterior_penalty(mv - last_mv, MV_RATE_MIN, MV_RATE_MAX, METHOD))
    reward  = -(cost + penalty)

y, ref_y : measured outputs and their references; mv : manipulated variables applied now;
last_mv : manipulated variables of the previous step; ref_mv : MV references (default 0).
The reward is 0 at perfect tracking with no move and every bound met, negative otherwise.
Generated by course_lib.rewards on {date}. Edit the constants below freely (one value per
output or MV; math.inf means "no bound"), then load the file with
course_lib.rewards.load_reward_function.
"""
import math

import numpy as np

from course_lib.rewards import exterior_penalty

# --- Tracking cost: weights (>= 0) and scale factors (> 0) -----------------------
OUTPUT_WEIGHTS = {output_weights}  # per output
MV_WEIGHTS = {mv_weights}  # per MV, deviation from ref_mv
MV_RATE_WEIGHTS = {mv_rate_weights}  # per MV, move mv - last_mv
OUTPUT_SCALES = {output_scales}  # per output
MV_SCALES = {mv_scales}  # per MV

# --- Bounds (engineering units; -math.inf / math.inf: no bound) ------------------
OUTPUT_MIN = {output_min}
OUTPUT_MAX = {output_max}
MV_MIN = {mv_min}
MV_MAX = {mv_max}
MV_RATE_MIN = {mv_rate_min}  # on mv - last_mv per step
MV_RATE_MAX = {mv_rate_max}

# --- Constraint penalties (weights >= 0; METHOD: "step" or "quadratic") ----------
OUTPUT_PENALTY_WEIGHT = {output_penalty_weight!r}
MV_PENALTY_WEIGHT = {mv_penalty_weight!r}
MV_RATE_PENALTY_WEIGHT = {mv_rate_penalty_weight!r}
METHOD = "{method}"  # "step": +1 per violated bound; "quadratic": squared distance


def _vector(name, value, n, what):
    """value as an array of n finite numbers (a scalar is fine when n == 1)."""
    arr = np.atleast_1d(np.asarray(value, dtype=float))
    if arr.shape != (n,):
        raise ValueError(f"reward: {{name}} must hold {{n}} value(s), one per {{what}}, got shape {{arr.shape}}.")
    if not np.isfinite(arr).all():
        raise ValueError(f"reward: {{name}} contains NaN or inf; check the signal you pass in.")
    return arr


def terms(y, ref_y, mv, last_mv, ref_mv=None):
    """The cost and penalty pieces; reward = -(sum of the values)."""
    ny, nu = len(OUTPUT_WEIGHTS), len(MV_RATE_WEIGHTS)
    y = _vector("y", y, ny, "output")
    ref_y = _vector("ref_y", ref_y, ny, "output")
    mv = _vector("mv", mv, nu, "manipulated variable")
    last_mv = _vector("last_mv", last_mv, nu, "manipulated variable")
    ref_mv = np.zeros(nu) if ref_mv is None else _vector("ref_mv", ref_mv, nu, "manipulated variable")

    # Scaled errors and moves
    dy = (ref_y - y) / np.asarray(OUTPUT_SCALES)
    dmv = (ref_mv - mv) / np.asarray(MV_SCALES)
    move = mv - last_mv
    dmvrate = move / np.asarray(MV_SCALES)

    # Quadratic cost, weights applied to the scaled quantities
    tracking = float(np.sum((np.asarray(OUTPUT_WEIGHTS) * dy) ** 2))
    mv_cost = float(np.sum((np.asarray(MV_WEIGHTS) * dmv) ** 2))
    mv_rate_cost = float(np.sum((np.asarray(MV_RATE_WEIGHTS) * dmvrate) ** 2))

    # Penalties for violating the bounds
    output_penalty = OUTPUT_PENALTY_WEIGHT * float(np.sum(exterior_penalty(y, OUTPUT_MIN, OUTPUT_MAX, METHOD)))
    mv_penalty = MV_PENALTY_WEIGHT * float(np.sum(exterior_penalty(mv, MV_MIN, MV_MAX, METHOD)))
    mv_rate_penalty = MV_RATE_PENALTY_WEIGHT * float(
        np.sum(exterior_penalty(move, MV_RATE_MIN, MV_RATE_MAX, METHOD))
    )
    return {{
        "tracking": tracking,
        "mv": mv_cost,
        "mv_rate": mv_rate_cost,
        "output_penalty": output_penalty,
        "mv_penalty": mv_penalty,
        "mv_rate_penalty": mv_rate_penalty,
    }}


def reward(y, ref_y, mv, last_mv, ref_mv=None):
    """-(cost + penalty) for one step (see the module docstring)."""
    t = terms(y, ref_y, mv, last_mv, ref_mv)
    return -(t["tracking"] + t["mv"] + t["mv_rate"] + t["output_penalty"] + t["mv_penalty"] + t["mv_rate_penalty"])
'''


@dataclass
class GeneratedMPCReward:
    """A reward generated from an :class:`MPCSpec`; call it as ``reward(y, ref_y, mv, last_mv, ref_mv=None)``.

    ``y`` and ``ref_y`` hold one value per output, ``mv``, ``last_mv`` and ``ref_mv`` one per
    manipulated variable (a scalar is accepted where there is only one). ``ref_mv=None`` means
    the MV references are zero. Inputs of the wrong length or with NaN/inf raise ``ValueError``.
    """

    spec: MPCSpec

    def __post_init__(self):
        if not isinstance(self.spec, MPCSpec):
            raise TypeError(f"spec must be an MPCSpec, got {type(self.spec).__name__}.")

    def terms(self, y, ref_y, mv, last_mv, ref_mv=None) -> dict[str, float]:
        """The cost and penalty pieces, keyed by :data:`TERM_NAMES`; the reward is minus their sum."""
        s = self.spec
        y = _signal("y", y, s.ny, "output")
        ref_y = _signal("ref_y", ref_y, s.ny, "output")
        mv = _signal("mv", mv, s.nu, "manipulated variable")
        last_mv = _signal("last_mv", last_mv, s.nu, "manipulated variable")
        ref_mv = np.zeros(s.nu) if ref_mv is None else _signal("ref_mv", ref_mv, s.nu, "manipulated variable")

        dy = (ref_y - y) / np.asarray(s.output_scales)
        dmv = (ref_mv - mv) / np.asarray(s.mv_scales)
        move = mv - last_mv
        dmvrate = move / np.asarray(s.mv_scales)

        def penalty(x, lo, hi) -> float:
            return float(np.sum(exterior_penalty(x, list(lo), list(hi), s.method)))

        return {
            "tracking": float(np.sum((np.asarray(s.output_weights) * dy) ** 2)),
            "mv": float(np.sum((np.asarray(s.mv_weights) * dmv) ** 2)),
            "mv_rate": float(np.sum((np.asarray(s.mv_rate_weights) * dmvrate) ** 2)),
            "output_penalty": s.output_penalty_weight * penalty(y, s.output_min, s.output_max),
            "mv_penalty": s.mv_penalty_weight * penalty(mv, s.mv_min, s.mv_max),
            "mv_rate_penalty": s.mv_rate_penalty_weight * penalty(move, s.mv_rate_min, s.mv_rate_max),
        }

    def __call__(self, y, ref_y, mv, last_mv, ref_mv=None) -> float:
        t = self.terms(y, ref_y, mv, last_mv, ref_mv)
        # Same summation order as the generated source, so both give identical floats.
        return -(t["tracking"] + t["mv"] + t["mv_rate"] + t["output_penalty"] + t["mv_penalty"] + t["mv_rate_penalty"])

    @property
    def source(self) -> str:
        """The reward as a readable Python module defining ``reward`` and ``terms``."""
        s = self.spec
        lists = {
            name: _format_list(getattr(s, name))
            for name in (
                "output_weights",
                "mv_weights",
                "mv_rate_weights",
                "output_scales",
                "mv_scales",
                "output_min",
                "output_max",
                "mv_min",
                "mv_max",
                "mv_rate_min",
                "mv_rate_max",
            )
        }
        return _TEMPLATE.format(
            ny=s.ny,
            nu=s.nu,
            date=_dt.date.today().isoformat(),
            output_penalty_weight=s.output_penalty_weight,
            mv_penalty_weight=s.mv_penalty_weight,
            mv_rate_penalty_weight=s.mv_rate_penalty_weight,
            method=s.method,
            **lists,
        )

    def save(self, path) -> pathlib.Path:
        """Write :attr:`source` to ``path`` (a ``.py`` file) and return the path."""
        return save_source(self.source, path)


def generate_mpc_reward_function(spec: MPCSpec) -> GeneratedMPCReward:
    """Reward from a linear MPC-style specification (see the module docstring for the formula).

    Parameters
    ----------
    spec : MPCSpec
        Weights, scale factors, bounds and penalty settings.

    Returns
    -------
    GeneratedMPCReward
        Callable as ``reward(y, ref_y, mv, last_mv, ref_mv=None)``, with ``terms``,
        ``source`` and ``save``.
    """
    if not isinstance(spec, MPCSpec):
        raise TypeError(f"spec must be an MPCSpec, got {type(spec).__name__}.")
    return GeneratedMPCReward(spec)
