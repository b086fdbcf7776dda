"""The axes every figure of :mod:`course_lib.viz.plots` draws on: the caller's or a new figure's,
a long title wrapped, two rows over a shared x-axis, and the rows' common finish."""


def _axes(ax, **subplot_kw):
    import matplotlib.pyplot as plt

    if ax is not None:
        return ax.figure, ax
    fig, ax = plt.subplots(figsize=(8, 4), **subplot_kw)
    return fig, ax


def _long_title(ax, title: str, width: int = 72) -> None:
    """``title`` on ``ax``, wrapped onto two lines (and a size smaller) where it is longer than ``width``."""
    import textwrap

    if len(title) > width:
        ax.set_title(textwrap.fill(title, width), fontsize=10)
    else:
        ax.set_title(title)


def _two_rows(sharex: bool = True):
    import matplotlib.pyplot as plt

    return plt.subplots(2, 1, figsize=(8, 5), sharex=sharex, constrained_layout=True)


def _finish_rows(axes, title: str | None = None) -> None:
    """A light grid and a legend on each of ``axes`` (a figure's rows), and ``title``, where given,
    over the first, a size smaller."""
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    if title:
        axes[0].set_title(title, fontsize=10)
