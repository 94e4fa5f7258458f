"""The finishing touches every plot of the project shares: labelled axes with units, a grid, a
legend, and a PNG written without a display (Agg)."""

from __future__ import annotations

import pathlib

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)


def finish(
    fig, ax, path: pathlib.Path, *, title: str, xlabel: str, ylabel: str, equal: bool = False, legend: bool = True
) -> None:
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    if equal:
        ax.set_aspect('equal', adjustable='datalim')
    ax.grid(True, alpha=0.3)
    if legend:
        ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
