"""Writing matplotlib figures as PNG files: one saver for every report that makes them."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

__all__ = ["figure_saver"]


def figure_saver(folder: str | Path, files: list[Path], dpi: int) -> Callable:
    """``save(fig, name)``: lay ``fig`` out tight, write it to ``folder/name.png`` at ``dpi``, close it
    and append the path to ``files``."""
    import matplotlib.pyplot as plt

    folder = Path(folder)

    def save(fig, name: str) -> Path:
        fig.tight_layout()
        path = folder / f"{name}.png"
        fig.savefig(path, dpi=dpi)
        plt.close(fig)
        files.append(path)
        return path

    return save
