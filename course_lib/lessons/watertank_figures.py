"""Lesson 4's figures (:mod:`course_lib.lessons.watertank`): the water tank's schematic and a
closed-loop step response inside the requirement's band.

Drawn with matplotlib on the axes of :mod:`course_lib.viz.plot_axes`; the lesson imports this
module when it draws."""

from __future__ import annotations

import numpy as np

from ..viz.plot_axes import _axes

__all__ = ["plot_tank_schematic", "plot_step_response"]


def plot_tank_schematic(level: float = 0.55, target: float = 0.75, ax=None, title: str | None = None):
    """A schematic of lesson 4's water tank: the pump (voltage ``V``) filling it at ``b V``, the
    valve draining it at ``a sqrt(H)``, the level ``H`` and the reference it should reach.
    ``level`` and ``target`` are drawn as fractions of the tank's height."""
    from matplotlib import patches

    fig, ax = _axes(ax)
    ax.set_aspect("equal")
    x0, x1, y0, y1 = 2.0, 6.0, 1.0, 6.0
    water = y0 + level * (y1 - y0)
    ax.add_patch(patches.Rectangle((x0, y0), x1 - x0, water - y0, color="tab:blue", alpha=0.35))
    ax.plot([x0, x0, x1, x1], [y1, y0, y0, y1], color="black", lw=2.5)
    ref = y0 + target * (y1 - y0)
    ax.plot([x0, x1], [ref, ref], color="tab:green", ls="--", lw=1.5)
    ax.text(x1 + 0.15, ref, "reference $h_f$", va="center", color="tab:green")
    ax.annotate("", xy=(x0 - 0.3, water), xytext=(x0 - 0.3, y0), arrowprops={"arrowstyle": "<->"})
    ax.text(x0 - 0.45, (y0 + water) / 2, "$H$", ha="right", va="center", fontsize=12)
    ax.text((x0 + x1) / 2, (y0 + water) / 2, "area $A$", ha="center", va="center")
    # pump and inflow
    ax.add_patch(patches.Circle((0.8, y1 + 0.9), 0.6, fill=False, lw=2))
    ax.text(0.8, y1 + 0.9, "pump", ha="center", va="center", fontsize=8)
    ax.plot([1.4, 3.0, 3.0], [y1 + 0.9, y1 + 0.9, y1 + 0.2], color="tab:blue", lw=2)
    ax.annotate("", xy=(3.0, water + 0.15), xytext=(3.0, y1 + 0.2), arrowprops={"arrowstyle": "->", "color": "tab:blue"})
    ax.text(3.2, y1 + 1.15, "inflow $b\\,V$ (the agent sets $V$)", fontsize=10)
    # valve and outflow
    ax.plot([x1 - 0.8, x1 - 0.8, x1 + 1.6], [y0, y0 - 0.5, y0 - 0.5], color="tab:blue", lw=2)
    ax.add_patch(patches.Polygon([[x1 + 0.2, y0 - 0.25], [x1 + 0.2, y0 - 0.75], [x1 + 0.7, y0 - 0.5]], color="gray"))
    ax.add_patch(patches.Polygon([[x1 + 1.2, y0 - 0.25], [x1 + 1.2, y0 - 0.75], [x1 + 0.7, y0 - 0.5]], color="gray"))
    ax.annotate("", xy=(x1 + 2.4, y0 - 0.5), xytext=(x1 + 1.6, y0 - 0.5), arrowprops={"arrowstyle": "->", "color": "tab:blue"})
    ax.text(x1 + 0.7, y0 - 1.1, "valve: outflow $a\\sqrt{H}$", ha="center", fontsize=10)
    ax.text((x0 + x1) / 2, y0 - 2.0, "$A\\,dH/dt = b\\,V - a\\sqrt{H}$", ha="center", fontsize=13)
    ax.set(xlim=(-0.2, 9.5), ylim=(-1.5, 8.5))
    ax.axis("off")
    ax.set_title(title or "The water tank: the agent drives the pump to bring the level H to the reference")
    return fig


def plot_step_response(run: dict, spec=None, ax=None, title: str | None = None, label: str = "water level H"):
    """A closed-loop step response inside the requirement's bound envelope.

    ``run`` has arrays ``t`` and ``h`` (as returned by the lesson's ``simulate``) and optionally
    ``v`` (the control signal, drawn on a second axis).
    """
    fig, ax = _axes(ax)
    t, y = np.asarray(run["t"]), np.asarray(run["h"])
    if spec is not None:
        tt = np.linspace(spec.step_time, max(t[-1], spec.step_time + spec.settling_time + 1), 600)
        lo, hi = spec.envelope(tt)
        top = np.nanmax(np.r_[y, hi[np.isfinite(hi)]]) + 0.3
        bottom = np.nanmin(np.r_[y, lo[np.isfinite(lo)]]) - 0.3
        ax.fill_between(tt, hi, top, step="post", color="tab:red", alpha=0.12, lw=0, label="requirement violated")
        ax.fill_between(tt, bottom, lo, step="post", color="tab:red", alpha=0.12, lw=0)
        ax.plot(tt, hi, color="tab:red", lw=1)
        ax.plot(tt, lo, color="tab:red", lw=1)
        ax.axhline(spec.final_value, color="k", ls=":", lw=1, label="reference")
        ax.set_ylim(bottom, top)
    ax.plot(t, y, color="tab:blue", lw=2, label=label)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("level (m)")
    ax.grid(True, alpha=0.3)
    if "v" in run and len(run["v"]):
        ax2 = ax.twinx()
        ax2.step(t[1:], run["v"], where="pre", color="tab:green", alpha=0.6, lw=1)
        ax2.set_ylabel("pump voltage (V)", color="tab:green")
        ax2.tick_params(axis="y", colors="tab:green")
    ax.legend(loc="center right", fontsize=9, framealpha=0.9)
    m = run.get("metrics")
    if title is None and m:
        verdict = "meets" if m["meets_requirement"] else "violates"
        title = (
            f"{verdict} the requirement: rise {m['rise_time']:.2f} s, settling {m['settling_time']:.2f} s, "
            f"overshoot {m['overshoot']:.1f} %, undershoot {m['undershoot']:.1f} %"
        )
    if title:
        ax.set_title(title, fontsize=10)
    return fig
