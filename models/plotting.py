"""What every figure of the model library does last."""

from __future__ import annotations

from pathlib import Path


def save_figure(fig, path: str | Path, dpi: int = 110) -> None:
    """Lay ``fig`` out, write it to ``path`` and close it (figures are made in batches,
    so an open figure would only hold memory).  The layout is matplotlib's constrained
    one: tight_layout warns ("not applied") on figures with legends or colour bars
    outside their axes."""
    import matplotlib.pyplot as plt

    if fig.get_layout_engine() is None:
        fig.set_layout_engine("constrained")
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
