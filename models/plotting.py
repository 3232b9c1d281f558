"""What every figure of the model library does last."""

from __future__ import annotations

from pathlib import Path


def save_figure(fig, path: str | Path, dpi: int = 110) -> None:
    """Lay ``fig`` out tightly, write it to ``path`` and close it (figures are made in batches,
    so an open figure would only hold memory)."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
