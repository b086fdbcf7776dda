"""Figures that explain a lesson's set-up rather than a run: the water tank's schematic, where
random resets put the ball, rendered frames side by side, an exploration-noise sample and penalty
functions."""

from __future__ import annotations

import numpy as np

from .plot_axes import _axes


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


def plot_reset_positions(points, plate_half_size: float, reset_range: float | None = None, ax=None, title: str | None = None):
    """Where random resets put the ball, as seen from above: ``points`` ``(n, 2)`` (m) on the
    plate's square, with the square the resets draw from (``reset_range``, half-width, m)."""
    from matplotlib import patches

    fig, ax = _axes(ax)
    pts = 100 * np.asarray(points, dtype=float)
    h = 100 * plate_half_size
    ax.add_patch(patches.Rectangle((-h, -h), 2 * h, 2 * h, fill=False, lw=2, color="black", label="plate edge"))
    if reset_range is not None:
        r = 100 * reset_range
        ax.add_patch(patches.Rectangle((-r, -r), 2 * r, 2 * r, fill=False, ls="--", color="tab:orange", label="reset range"))
    ax.scatter(pts[:, 0], pts[:, 1], s=10, alpha=0.6, color="tab:blue", label=f"{len(pts)} resets")
    ax.plot(0, 0, "k+", ms=12)
    ax.set(xlabel="x on the plate (cm)", ylabel="y on the plate (cm)", xlim=(-1.1 * h, 1.1 * h), ylim=(-1.1 * h, 1.1 * h))
    ax.set_aspect("equal")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(title or "Where the ball starts after a random reset")
    return fig


def show_images(images: dict, width: float = 4.6, title: str | None = None):
    """Rendered frames side by side, ``{caption: RGB array}``; returns the figure."""
    import matplotlib.pyplot as plt

    n = max(1, len(images))
    first = next(iter(images.values())) if images else np.zeros((3, 4, 3))
    aspect = first.shape[0] / first.shape[1]
    fig, axes = plt.subplots(1, n, figsize=(width * n, width * aspect + 0.6), constrained_layout=True)
    for ax, (caption, image) in zip(np.atleast_1d(axes), images.items(), strict=False):
        ax.imshow(image)
        ax.set_title(caption)
        ax.axis("off")
    if title:
        fig.suptitle(title)
    return fig


def plot_noise(noise: np.ndarray, dt: float, columns: int = 3, ax=None, title: str | None = None):
    """The first ``columns`` components of an exploration-noise sample ``(steps, n)`` against
    time (``dt`` s per step)."""
    fig, ax = _axes(ax)
    noise = np.asarray(noise, dtype=float)
    ax.plot(dt * np.arange(1, len(noise) + 1), noise[:, :columns], lw=1.2)
    ax.set(xlabel="time (s)", ylabel="noise (action units)")
    ax.set_title(title or f"Exploration noise of {columns} joints over one episode")
    ax.grid(True, alpha=0.3)
    return fig


def plot_penalties(penalties: dict, xmin: float, xmax: float, ax=None, title: str | None = None):
    """Penalty functions ``{name: f(x, xmin, xmax)}`` against ``x``, with the allowed band shaded."""
    fig, ax = _axes(ax)
    span = xmax - xmin
    x = np.linspace(xmin - span / 2, xmax + span / 2, 801)
    ax.axvspan(xmin, xmax, color="tab:green", alpha=0.1, label="inside the bounds")
    for name, f in penalties.items():
        ax.plot(x, f(x, xmin, xmax), lw=2, label=name)
    ax.set(xlabel="x", ylabel="penalty", ylim=(-0.05, 1.6))
    ax.set_title(title or f"Penalties for {xmin:g} <= x <= {xmax:g}")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper center", ncols=3)
    return fig
