"""Figures for reports (``reproduce``, ``bench``): matplotlib on the headless Agg backend, loaded on first use."""

from __future__ import annotations

from pathlib import Path


def pyplot():
    """``matplotlib.pyplot`` on the Agg backend (files only; no display needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save(fig, out: Path, name: str, files: list[str] | None = None, dpi: int = 110) -> None:
    """Lay out ``fig``, write it as ``out / name``, close it, and append ``name`` to ``files``."""
    fig.tight_layout()
    fig.savefig(Path(out) / name, dpi=dpi)
    pyplot().close(fig)
    if files is not None:
        files.append(name)
