"""Figure style shared by the experiments: one look, sized for a paper column, PNG out."""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from irss_mj.io import write_atomic  # noqa: E402

#: Colours by meaning, the same in every figure.
COLORS = {"learning": "#1f5fa8", "baseline": "#8a8a8a", "linear": "#7b4fa0",
          "fixed": "#d4871c", "ally": "#1f5fa8",
          "opponent": "#c0392b", "blocking": "#2e8b57", "wait_for_pass": "#1f5fa8",
          "intercept": "#d4871c", "guard_the_goal": "#7b4fa0"}

STYLE = {"figure.dpi": 150, "savefig.dpi": 150, "font.size": 9, "axes.titlesize": 9,
         "axes.labelsize": 9, "legend.fontsize": 8, "xtick.labelsize": 8,
         "ytick.labelsize": 8, "axes.spines.top": False, "axes.spines.right": False,
         "axes.grid": True, "grid.alpha": 0.3, "lines.linewidth": 1.4}


def figure(ncols: int = 1, nrows: int = 1, width_in: float = 3.5, height_in: float = 2.6,
           **kwargs):
    """A figure in the house style: (fig, axes)."""
    with plt.rc_context(STYLE):
        fig, axes = plt.subplots(nrows, ncols, figsize=(width_in * ncols, height_in * nrows),
                                 squeeze=False, **kwargs)
    for ax in axes.ravel():
        for k, v in (("top", False), ("right", False)):
            ax.spines[k].set_visible(v)
        ax.grid(True, alpha=0.3)
        ax.tick_params(labelsize=8)
        ax.xaxis.label.set_size(9)
        ax.yaxis.label.set_size(9)
        ax.title.set_size(9)
    return fig, (axes[0, 0] if axes.size == 1 else axes)


def band(ax, x, mean, low, high, label: str, color: str | None = None, start: int = 0,
         **kwargs) -> None:
    """A mean line with its shaded band, the band from index ``start`` on (a trailing
    window's band over its first, short samples is t-wide and would set the axis)."""
    line, = ax.plot(x, mean, label=label, color=color, **kwargs)
    x, low, high = np.asarray(x)[start:], np.asarray(low)[start:], np.asarray(high)[start:]
    if len(x) and not np.allclose(low, high):
        ax.fill_between(x, low, high, color=line.get_color(), alpha=0.2, linewidth=0)


def save(fig, path: str | os.PathLike) -> Path:
    """Write the figure as PNG, atomically, and close it."""
    import io

    buf = io.BytesIO()
    with plt.rc_context(STYLE):
        fig.tight_layout()
        fig.savefig(buf, format="png")
    plt.close(fig)
    return write_atomic(path, buf.getvalue())
