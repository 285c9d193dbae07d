"""A matplotlib figure written as PNG: its folder made, the file whole or not at all (collabots_ros/atomic.py)."""
from __future__ import annotations

from pathlib import Path


def save_figure(fig, path: Path) -> Path:
    """Write a matplotlib figure as PNG (its folder made, atomically) and close it."""
    import matplotlib.pyplot as plt

    from collabots_ros.atomic import atomic_path
    fig.tight_layout()
    path = Path(path)
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=110, format=path.suffix.lstrip(".").lower() or "png")
    finally:
        plt.close(fig)
    return path
