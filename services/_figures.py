"""Pictures a researcher looks at: archive heatmaps and map renders, as PNG bytes."""

import io

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from ribs.archives import GridArchive  # noqa: E402
from ribs.visualize import grid_archive_heatmap  # noqa: E402

from services._config import ExperimentConfig  # noqa: E402


def _png(figure) -> bytes:
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=110, bbox_inches="tight")
    plt.close(figure)
    return buffer.getvalue()


def render_map_png(obstacles: np.ndarray, starts=None, goals=None, title: str = "") -> bytes:
    """A map render: obstacles black, free white, optional starts (green) and goals (red)."""
    obstacles = np.asarray(obstacles, dtype=bool)
    height, width = obstacles.shape
    scale = max(3.0, min(8.0, 400 / max(height, width) / 10))
    figure, axes = plt.subplots(figsize=(scale * width / max(height, width) * 1.6, scale * height / max(height, width) * 1.6))
    axes.imshow(obstacles, cmap="gray_r", vmin=0, vmax=1, interpolation="nearest")
    if starts:
        rows, cols = zip(*starts)
        axes.scatter(cols, rows, s=12, c="tab:green", marker="o", label="start")
    if goals:
        rows, cols = zip(*goals)
        axes.scatter(cols, rows, s=12, c="tab:red", marker="x", label="goal")
    if starts or goals:
        axes.legend(loc="upper right", fontsize=7, framealpha=0.8)
    axes.set_xticks([])
    axes.set_yticks([])
    axes.set_title(title, fontsize=9)
    return _png(figure)


def archive_heatmap_png(config: ExperimentConfig, measures: np.ndarray, values: np.ndarray, label: str, cmap: str) -> bytes:
    """Heatmap of an archive: one value per filled cell.

    Only the first two measures are drawn; with more, a cell shows the last elite
    drawn onto it.

    Parameters
    ----------
    config : ExperimentConfig
        Gives the archive's measures, ranges and bins.
    measures : np.ndarray
        (n, k) measures of the elites.
    values : np.ndarray
        (n,) the value shown per elite (e.g. CPU seconds or success rate).
    label : str
        Colour-bar label.
    cmap : str
        Matplotlib colour map: "viridis" (yellow = high), "viridis_r" (yellow = low),
        or a diverging one ("coolwarm") for signed differences, centred on zero.
    """
    specs = config.measures[:2]
    measures = np.asarray(measures, dtype=np.float64).reshape(len(values), -1)[:, : len(specs)]
    archive = GridArchive(
        solution_dim=1,
        dims=[m.bins for m in specs],
        ranges=[(m.low, m.high) for m in specs],
    )
    if len(values):
        archive.add(np.zeros((len(values), 1)), np.asarray(values, dtype=np.float64), np.asarray(measures, dtype=np.float64))
    figure, axes = plt.subplots(figsize=(6.4, 5.2) if len(specs) > 1 else (8, 2.4))
    finite = np.asarray(values, dtype=np.float64)
    vmin, vmax = (float(finite.min()), float(finite.max())) if len(finite) else (0.0, 1.0)
    if cmap == "coolwarm":
        vmax = max(abs(vmin), abs(vmax), 1e-9)
        vmin = -vmax
    if vmin == vmax:
        vmin, vmax = vmin - 0.5, vmax + 0.5
    grid_archive_heatmap(archive, ax=axes, cmap=cmap, vmin=vmin, vmax=vmax, cbar_kwargs={"label": label})
    axes.set_xlabel(specs[0].name)
    if len(specs) > 1:
        axes.set_ylabel(specs[1].name)
    axes.set_title(f"{config.name}: {len(values)} filled cells", fontsize=10)
    return _png(figure)
