"""Pictures a researcher looks at: archive heatmaps and map renders, as PNG bytes."""

import io
from dataclasses import dataclass
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")
import matplotlib.patches  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from ribs.archives import GridArchive  # noqa: E402
from ribs.visualize import grid_archive_heatmap  # noqa: E402

from mapf import parse_map, parse_scen  # noqa: E402
from services._config import ExperimentConfig  # noqa: E402
from services.generator import NCAGenerator, seed_map  # noqa: E402

if TYPE_CHECKING:
    from services._service import Coordinator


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
    # (0, k) for an empty archive: reshape cannot infer k from no values.
    measures = np.asarray(measures, dtype=np.float64).reshape(len(values), len(config.measures))[:, : len(specs)]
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


# -- the paper's figures ----------------------------------------------------------------
# Orange marks cells whose map got "no solution" from an algorithm (PBS) on an instance.
NO_SOLUTION_COLOUR = "#ff7f0e"
GROWTH_STEPS = (0, 10, 20, 30, 50)


@dataclass(frozen=True)
class ColourScale:
    """How a heatmap colours its values: a fixed range, as the paper's figures use."""

    label: str
    cmap: str
    vmin: float
    vmax: float

    def as_dict(self) -> dict:
        """JSON-ready form (the dashboard draws with the same scale)."""
        return {"label": self.label, "cmap": self.cmap, "vmin": self.vmin, "vmax": self.vmax}


@dataclass(frozen=True)
class CellValue:
    """One filled archive cell as a figure shows it."""

    index: int
    grid_index: tuple[int, ...]
    measures: tuple[float, ...]
    value: float
    objective: float
    evaluation_id: int
    no_solution: tuple[str, ...]

    def as_dict(self) -> dict:
        """JSON-ready form."""
        return {
            "index": self.index, "grid_index": list(self.grid_index), "measures": list(self.measures),
            "value": self.value, "objective": self.objective, "evaluation_id": self.evaluation_id,
            "no_solution": list(self.no_solution),
        }  # fmt: skip


@dataclass(frozen=True)
class ArchiveFigureData:
    """What an archive figure needs: the config, the colour scale and the filled cells."""

    config: ExperimentConfig
    scale: ColourScale
    cells: list[CellValue]


def _grid_shape(config: ExperimentConfig) -> tuple[int, int]:
    """(rows, columns) of the drawn grid: measure 2 upwards, measure 1 to the right."""
    specs = config.measures[:2]
    return (specs[1].bins if len(specs) > 1 else 1), specs[0].bins


def _cell_grid(data: ArchiveFigureData) -> tuple[np.ndarray, np.ndarray, dict[tuple[int, int], CellValue]]:
    """Value grid (NaN = empty), no-solution mask, and the cell drawn at each (row, col).

    With more than two measures several cells share a drawn square: the one with the
    highest objective is shown.
    """
    rows, cols = _grid_shape(data.config)
    values = np.full((rows, cols), np.nan)
    marked = np.zeros((rows, cols), dtype=bool)
    shown: dict[tuple[int, int], CellValue] = {}
    for cell in data.cells:
        key = (cell.grid_index[1] if len(cell.grid_index) > 1 else 0, cell.grid_index[0])
        if key in shown and shown[key].objective >= cell.objective:
            continue
        shown[key] = cell
        values[key] = cell.value
        marked[key] = bool(cell.no_solution)
    return values, marked, shown


def _cell_centre(config: ExperimentConfig, row: int, col: int) -> tuple[float, float]:
    """Data coordinates of a drawn cell's centre."""
    specs = config.measures[:2]
    x_edges = np.linspace(specs[0].low, specs[0].high, specs[0].bins + 1)
    x = (x_edges[col] + x_edges[col + 1]) / 2
    if len(specs) < 2:
        return float(x), 0.5
    y_edges = np.linspace(specs[1].low, specs[1].high, specs[1].bins + 1)
    return float(x), float((y_edges[row] + y_edges[row + 1]) / 2)


def draw_archive(axes, data: ArchiveFigureData, colourbar: bool = True):
    """Draw an archive heatmap on ``axes`` on its fixed scale; no-solution cells orange."""
    config, scale = data.config, data.scale
    values, marked, _ = _cell_grid(data)
    specs = config.measures[:2]
    x_edges = np.linspace(specs[0].low, specs[0].high, specs[0].bins + 1)
    y_edges = np.linspace(specs[1].low, specs[1].high, specs[1].bins + 1) if len(specs) > 1 else np.array([0.0, 1.0])
    axes.set_facecolor("#f2f2f2")  # empty cells: light grey, distinct from every colour of the scales
    # Thin outlines (on grids small enough) keep near-white cells of diverging scales apart from empty ones.
    edges = {"edgecolors": (0, 0, 0, 0.25), "linewidth": 0.3} if max(values.shape) <= 40 else {}
    mesh = axes.pcolormesh(x_edges, y_edges, np.ma.masked_invalid(values), cmap=scale.cmap, vmin=scale.vmin,
                           vmax=scale.vmax, shading="flat", **edges)  # fmt: skip
    if marked.any():
        overlay = np.ma.masked_where(~marked, np.ones_like(values))
        axes.pcolormesh(x_edges, y_edges, overlay, cmap=matplotlib.colors.ListedColormap([NO_SOLUTION_COLOUR]), shading="flat")
        axes.legend(handles=[matplotlib.patches.Patch(color=NO_SOLUTION_COLOUR, label="no solution on an instance")],
                    loc="upper left", bbox_to_anchor=(0, -0.12), fontsize=8, frameon=False)  # fmt: skip
    axes.set_xlabel(specs[0].name)
    axes.set_ylabel(specs[1].name if len(specs) > 1 else "")
    if len(specs) < 2:
        axes.set_yticks([])
    if colourbar:
        axes.figure.colorbar(mesh, ax=axes, label=scale.label, fraction=0.05, pad=0.02)
    return mesh


def archive_figure_png(data: ArchiveFigureData, title: str) -> bytes:
    """The paper's archive figure: the heatmap on its fixed colour scale."""
    rows, cols = _grid_shape(data.config)
    figure, axes = plt.subplots(figsize=(6.4, 5.4) if rows > 1 else (8, 2.6))
    draw_archive(axes, data)
    axes.set_title(f"{title}: {len(data.cells)} filled cells", fontsize=10)
    return _png(figure)


def _draw_map(axes, obstacles: np.ndarray, starts=(), goals=(), title: str = "") -> None:
    axes.imshow(np.asarray(obstacles, dtype=bool), cmap="gray_r", vmin=0, vmax=1, interpolation="nearest")
    # Start and goal of one agent share a colour, as in the paper's map panels.
    colours = plt.get_cmap("tab10")
    for agent, (start, goal) in enumerate(zip(starts, goals)):
        colour = colours(agent % 10)
        axes.scatter([start[1]], [start[0]], s=16, color=colour, marker="o", edgecolors="black", linewidths=0.3)
        axes.scatter([goal[1]], [goal[0]], s=22, color=colour, marker="*", edgecolors="black", linewidths=0.3)
    axes.set_xticks([])
    axes.set_yticks([])
    axes.set_title(title, fontsize=8)


@dataclass(frozen=True)
class MapPanel:
    """One of the representative maps beside the archive."""

    cell: CellValue
    obstacles: np.ndarray
    starts: tuple[tuple[int, int], ...]
    goals: tuple[tuple[int, int], ...]


def representative_cells(cells: list[CellValue], count: int = 4) -> list[CellValue]:
    """Cells spread over the archive: the highest and lowest value, then farthest-apart ones.

    Distances are taken between grid indices, so the picks cover the measure space.
    """
    if len(cells) <= count:
        return list(cells)
    ordered = sorted(cells, key=lambda cell: cell.value)
    picks = [ordered[-1], ordered[0]]
    points = np.array([cell.grid_index for cell in cells], dtype=np.float64)
    while len(picks) < count:
        chosen = np.array([pick.grid_index for pick in picks], dtype=np.float64)
        distance = np.min(np.linalg.norm(points[:, None, :] - chosen[None, :, :], axis=2), axis=1)
        picks.append(cells[int(np.argmax(distance))])
    return picks


def maps_figure_png(data: ArchiveFigureData, panels: list[MapPanel], title: str) -> bytes:
    """The archive with representative maps around it, each joined to its cell by a line."""
    figure = plt.figure(figsize=(11, 6.2))
    grid = figure.add_gridspec(2, 4, width_ratios=[1, 2.1, 2.1, 1], wspace=0.25, hspace=0.3)
    heat = figure.add_subplot(grid[:, 1:3])
    draw_archive(heat, data)
    heat.set_title(f"{title}: {len(data.cells)} filled cells", fontsize=10)
    slots = [grid[0, 0], grid[0, 3], grid[1, 0], grid[1, 3]]
    _, _, shown = _cell_grid(data)
    drawn = {cell.index: key for key, cell in shown.items()}
    for letter, panel, slot in zip("abcd", panels, slots):
        axes = figure.add_subplot(slot)
        name = f"({letter}) cell {panel.cell.index}: {panel.cell.value:.3g}"
        _draw_map(axes, panel.obstacles, panel.starts, panel.goals, name)
        key = drawn.get(panel.cell.index)
        if key is None:
            continue  # hidden under a higher-objective cell of the same square (> 2 measures)
        x, y = _cell_centre(data.config, *key)
        heat.annotate(letter, (x, y), ha="center", va="center", fontsize=9, fontweight="bold", color="white",
                      bbox={"boxstyle": "circle,pad=0.15", "fc": "black", "alpha": 0.7})  # fmt: skip
        left = slot.colspan.start == 0
        link = matplotlib.patches.ConnectionPatch(
            xyA=(1.0 if left else 0.0, 0.5), coordsA=axes.transAxes, xyB=(x, y), coordsB=heat.transData,
            color="black", linewidth=0.8, alpha=0.7,
        )  # fmt: skip
        figure.add_artist(link)
    return _png(figure)


def growth_figure_png(stages: list[tuple[str, np.ndarray]], title: str) -> bytes:
    """Maps of one NCA generator after given numbers of steps, left to right."""
    figure, axes = plt.subplots(1, len(stages), figsize=(2.3 * len(stages), 2.6))
    for panel, (label, obstacles) in zip(np.atleast_1d(axes), stages):
        _draw_map(panel, obstacles, title=label)
    figure.suptitle(title, fontsize=10)
    return _png(figure)


def history_figure_png(history: dict, title: str) -> bytes:
    """QD score and coverage of the result archive after each evaluation."""
    figure, score_axes = plt.subplots(figsize=(7, 3.6))
    evaluations = np.arange(1, len(history["qd_score"]) + 1)
    score_axes.plot(evaluations, history["qd_score"], color="tab:blue", label="QD score")
    score_axes.set_xlabel("evaluations")
    score_axes.set_ylabel("QD score", color="tab:blue")
    coverage_axes = score_axes.twinx()
    coverage_axes.plot(evaluations, 100 * np.asarray(history["coverage"]), color="tab:orange", label="coverage")
    coverage_axes.set_ylabel("coverage (%)", color="tab:orange")
    coverage_axes.set_ylim(0, max(1.0, 100 * max(history["coverage"], default=0.0)) * 1.05)
    score_axes.grid(alpha=0.3)
    score_axes.set_title(title, fontsize=10)
    return _png(figure)


def archive_history(config: ExperimentConfig, evaluations: list) -> dict:
    """QD score and coverage of the result archive after each evaluation, replayed.

    The store keeps only the latest figures, so they are rebuilt from the evaluations in
    the order they were told to CMA-MAE: each successful one enters its cell if it beats
    the elite there (as the result archive does), failed ones leave the archive as it is.
    The QD score is the sum over elites of objective minus ``threshold_min``.
    """
    specs = config.measures
    index = GridArchive(solution_dim=1, dims=[m.bins for m in specs], ranges=[(m.low, m.high) for m in specs])
    offset = config.search.threshold_min
    best: dict[int, float] = {}
    score, scores, coverage, iterations = 0.0, [], [], []
    cells = float(config.cell_count)
    for evaluation in evaluations:
        if evaluation.success:
            measures = np.clip(np.asarray(evaluation.measures, dtype=np.float64), index.lower_bounds, index.upper_bounds)
            cell = int(index.index_of(measures[None, :])[0])
            old = best.get(cell)
            if old is None or evaluation.objective > old:
                score += evaluation.objective - (offset if old is None else old)
                best[cell] = evaluation.objective
        scores.append(score)
        coverage.append(len(best) / cells)
        iterations.append(evaluation.iteration)
    return {"qd_score": scores, "coverage": coverage, "iteration": iterations}


class ExperimentFigures:
    """The paper's figures of one stored experiment, from the coordinator's data.

    Parameters
    ----------
    coordinator : Coordinator
        Gives experiments, their archives, evaluations and runs.
    """

    def __init__(self, coordinator: "Coordinator") -> None:
        self.coordinator = coordinator

    # -- data --------------------------------------------------------------------------
    def scale(self, config: ExperimentConfig, shown_values: list[float]) -> ColourScale:
        """The fixed colour scale of an experiment's heatmap.

        Runtime 0 to T (yellow = slow), work 0 to its cap, success rate 0 to 1 (yellow =
        low), a two-algorithm difference -L to L on a diverging scale (L = T, the cap, or
        1 for success rates); rank spreads and margins 0 to their largest value.
        """
        names = [a.name for a in config.algorithms]
        metric = self._metric(config)
        limits = [a.time_limit if metric == "runtime" else a.work_limit for a in config.algorithms]
        realization = config.objective.realization
        if realization == "difference":
            limit = 1.0 if metric == "rsr" else float(max(limits))
            quantity = "success rate" if metric == "rsr" else ("CPU s" if metric == "runtime" else "work")
            return ColourScale(f"{names[0]} - {names[1]} {quantity}", "RdBu_r", -limit, limit)
        if realization == "rank":
            key = "margin" if config.objective.target else "spread"
            top = max([abs(v) for v in shown_values] + [1e-9])
            return ColourScale(f"{metric} hardness {key}", "viridis", 0.0, top)
        if metric == "rsr":
            return ColourScale(f"{names[0]} success rate", "viridis_r", 0.0, 1.0)
        unit = "CPU s (T = {:g})".format(limits[0]) if metric == "runtime" else f"work (cap {limits[0]:g})"
        return ColourScale(f"{names[0]} mean {unit}", "viridis", 0.0, float(limits[0]))

    def _metric(self, config: ExperimentConfig) -> str:
        return config.objective.metric or self.coordinator.registry.info(config.algorithms[0].name).metric

    def value(self, config: ExperimentConfig, evaluation) -> float:
        """The value a cell shows (the objective rule's: a two-algorithm RSR difference shows success rates)."""
        return self.coordinator.display_value(config, evaluation).value

    def archive_data(self, experiment_id: int) -> ArchiveFigureData:
        """Config, colour scale and every filled cell with its shown value."""
        config = self.coordinator.config(self.coordinator.experiment(experiment_id))
        cells = []
        no_solution = self.coordinator.no_solution_runs(experiment_id)
        for cell, evaluation in self.coordinator.archive(experiment_id, maps=False):
            cells.append(CellValue(
                index=cell.cell_index,
                grid_index=tuple(cell.grid_index),
                measures=tuple(cell.measures),
                value=float(self.value(config, evaluation)),
                objective=cell.objective,
                evaluation_id=evaluation.id,
                no_solution=tuple(sorted(no_solution.get(evaluation.id, {}))),
            ))  # fmt: skip
        return ArchiveFigureData(config, self.scale(config, [c.value for c in cells]), cells)

    def history(self, experiment_id: int) -> dict:
        """QD score, coverage and iteration after each stored evaluation."""
        config = self.coordinator.config(self.coordinator.experiment(experiment_id))
        scores = self.coordinator.evaluations(experiment_id, ("iteration", "batch_index", "success", "objective", "measures"))
        return archive_history(config, scores)

    def growth(self, experiment_id: int, cell_index: int, steps: tuple[int, ...] = GROWTH_STEPS) -> list[tuple[str, np.ndarray]]:
        """The elite's map after each NCA step count (up to the config's), then repaired.

        The generator is deterministic, so running it for k steps gives the map it had
        after k steps of the full run.
        """
        config = self.coordinator.config(self.coordinator.experiment(experiment_id))
        _, evaluation = self.coordinator.elite(experiment_id, cell_index)
        total = config.generator.iterations
        wanted = sorted({step for step in steps if 0 <= step <= total} | {total})
        seed = seed_map(config.map.height, config.map.width)
        hidden = config.generator.hidden_channels
        params = np.frombuffer(evaluation.params, dtype=np.float32)[: NCAGenerator(1, hidden).num_params].copy()
        stages = [(f"step {step}", seed if step == 0 else NCAGenerator(step, hidden).generate(params, seed)[0]) for step in wanted]
        if evaluation.repaired_map is not None:
            stages.append(("repaired", parse_map(evaluation.repaired_map)))
        return stages

    def panel(self, cell: CellValue, agents_shown: int = 10) -> MapPanel:
        """A cell's map with the first agents of its first instance (10, as in the paper)."""
        experiment_id = self.coordinator.store.evaluation(cell.evaluation_id).experiment_id
        _, evaluation = self.coordinator.elite(experiment_id, cell.index)
        entries = parse_scen(self.coordinator.scen_text(evaluation, 0))[:agents_shown] if evaluation.scens else []
        return MapPanel(cell, parse_map(evaluation.repaired_map), tuple(e.start for e in entries), tuple(e.goal for e in entries))

    # -- figures -----------------------------------------------------------------------
    def _title(self, experiment_id: int) -> str:
        return f"[{experiment_id}] {self.coordinator.experiment(experiment_id).name}"

    def archive_png(self, experiment_id: int) -> bytes:
        """The archive heatmap on the paper's colour scale."""
        return archive_figure_png(self.archive_data(experiment_id), self._title(experiment_id))

    def maps_png(self, experiment_id: int, cells: list[int] | None = None) -> bytes:
        """The archive with four representative maps (or the given cells) joined to their cells."""
        data = self.archive_data(experiment_id)
        if cells:
            from services._service import NotFoundError  # here: _service imports this module

            by_index = {cell.index: cell for cell in data.cells}
            missing = [index for index in cells if index not in by_index]
            if missing:
                raise NotFoundError(f"cells {missing} of experiment {experiment_id} are empty")
            picks = [by_index[index] for index in cells[:4]]
        else:
            picks = representative_cells(data.cells)
        return maps_figure_png(data, [self.panel(cell) for cell in picks], self._title(experiment_id))

    def growth_png(self, experiment_id: int, cell_index: int | None = None) -> bytes:
        """The NCA growth of one elite's map (default: the highest-objective elite)."""
        if cell_index is None:
            pairs = self.coordinator.archive(experiment_id, maps=False)
            if not pairs:
                from services._service import NotFoundError  # here: _service imports this module

                raise NotFoundError(f"experiment {experiment_id} has no elite yet")
            cell_index = max(pairs, key=lambda pair: pair[0].objective)[0].cell_index
        stages = self.growth(experiment_id, cell_index)
        return growth_figure_png(stages, f"{self._title(experiment_id)}, cell {cell_index}: NCA growth")

    def history_png(self, experiment_id: int) -> bytes:
        """QD score and coverage over evaluations."""
        return history_figure_png(self.history(experiment_id), f"{self._title(experiment_id)}: QD score and coverage")
