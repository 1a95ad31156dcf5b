"""Figure conventions of the result folders: Agg backend, constrained layout, and
a caption under the axes that says what is plotted (for readers without the code)."""
from __future__ import annotations

import textwrap
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (after choosing the backend)

CAPTION_LINE = 0.16  # inches per caption line at fontsize 8
CAPTIONS: dict[Path, str] = {}  # every figure written by this process, for the result folders' index


def figure(rows: int = 1, cols: int = 1, size=(10, 5), **kw):
    return plt.subplots(rows, cols, figsize=size, squeeze=False, layout="constrained", **kw)


def save(fig, path: Path, caption: str, width: int = 150) -> Path:
    """Write the figure with `caption` wrapped below the axes."""
    text = "\n".join(textwrap.wrap(caption, width))
    bottom = (text.count("\n") + 1.5) * CAPTION_LINE / fig.get_size_inches()[1]
    fig.get_layout_engine().set(rect=(0, bottom, 1, 1 - bottom))
    fig.text(0.01, 0.005, text, fontsize=8, va="bottom", ha="left")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    CAPTIONS[Path(path)] = caption
    return Path(path)
