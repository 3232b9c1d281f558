"""What every figure of the model library does last."""

from __future__ import annotations

from pathlib import Path


def save_figure(fig, path: str | Path, dpi: int = 110) -> None:
    """Lay ``fig`` out, write it to ``path`` and close it (figures are made in batches,
    so an open figure would only hold memory).  The layout is matplotlib's constrained
    one; where it cannot fit (legends beside equal-aspect panels), the figure keeps
    matplotlib's default positions with room on the right for such legends, rather than
    printing the "not applied" warning that tight_layout used to print."""
    import warnings

    import matplotlib.pyplot as plt

    if fig.get_layout_engine() is None:
        fig.set_layout_engine("constrained")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        fig.savefig(path, dpi=dpi)
    failed = [w for w in caught if "not applied" in str(w.message)]
    if failed:
        fig.set_layout_engine("none")
        fig.subplotpars.update(left=0.05, right=0.86, wspace=0.15)
        for ax in fig.axes:
            if ax.get_subplotspec() is not None:
                ax.set_position(ax.get_subplotspec().get_position(fig))
        fig.savefig(path, dpi=dpi)
    for w in caught:
        if w not in failed:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    plt.close(fig)
