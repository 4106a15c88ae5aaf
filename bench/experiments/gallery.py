"""What the documentation gallery's scripts (``docs/gallery/plot_*.py``) share.

``QUICK`` is the docs test's switch (``TASKING_DOCS_QUICK=1``: every script takes its smallest
variant); :func:`show` puts a PNG an experiment wrote on a matplotlib figure of the PNG's own size,
which is what sphinx-gallery collects and shows.
"""

from __future__ import annotations

import io
import os
from pathlib import Path

import matplotlib.pyplot as plt

QUICK = os.environ.get("TASKING_DOCS_QUICK", "") not in ("", "0")


def show(png: Path | bytes, title: str | None = None) -> None:
    """Put a PNG (a file, or its bytes) on a figure of its own size, with an optional title."""
    img = plt.imread(io.BytesIO(png) if isinstance(png, bytes) else png)
    fig, ax = plt.subplots(figsize=(img.shape[1] / 100, img.shape[0] / 100), dpi=100)
    ax.imshow(img)
    ax.set_axis_off()
    if title is not None:
        ax.set_title(title, fontsize=9)
    fig.tight_layout()
