"""Frame strips and GIFs of simulated motions (RGB frames from a simulator's offscreen renderer)."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def save_frame_strip(
    frames: list[np.ndarray], path: str | Path, *, columns: int = 6, max_frames: int = 18
) -> Path:
    """Tile up to ``max_frames`` evenly spaced frames (H, W, 3) uint8 into one PNG; also write a GIF of all.

    Returns:
        The PNG path (the GIF is the same path with suffix ``.gif``).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if not frames:
        raise ValueError("save_frame_strip needs at least one frame")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    pick = np.unique(np.linspace(0, len(frames) - 1, min(max_frames, len(frames))).round().astype(int))
    rows = int(np.ceil(len(pick) / columns))
    cols = min(columns, len(pick))
    h, w = frames[0].shape[:2]
    fig, axes = plt.subplots(rows, cols, figsize=(cols * 2.4, rows * 2.4 * h / w), squeeze=False)
    for ax in axes.ravel():
        ax.axis("off")
    for ax, i in zip(axes.ravel(), pick, strict=False):
        ax.imshow(frames[i])
        ax.set_title(f"frame {i}", fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    try:
        from PIL import Image
    except ImportError:  # pragma: no cover - Pillow comes with matplotlib
        return path
    images = [Image.fromarray(np.asarray(f, dtype=np.uint8)) for f in frames]
    images[0].save(path.with_suffix(".gif"), save_all=True, append_images=images[1:], duration=100, loop=0)
    return path
