"""Figures that explain a set-up rather than a run: rendered frames side by side, an
exploration-noise sample and penalty functions. A lesson's own (the water tank's schematic, where
random resets put the ball) are beside the lesson (``course_lib/lessons/<lesson>_figures.py``)."""

from __future__ import annotations

import numpy as np

from .plot_axes import _axes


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
