"""The paper's figures: fixed colour scales, no-solution marks, four maps, NCA growth, QD history."""

import io
import subprocess
import sys

import matplotlib.image
import numpy as np
import pytest
from fastapi.testclient import TestClient

from api import create_app
from conftest import REPO
from mapf import parse_map
from services import Coordinator, ExperimentConfig, ExperimentFigures
from services._figures import ArchiveFigureData, CellValue, ColourScale, archive_figure_png
from services.generator import seed_map
from tiny_config import tiny_config

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def experiment(finished_tiny_experiment):
    """A finished tiny PIBT experiment in a data folder of its own: (settings, experiment id)."""
    return finished_tiny_experiment


@pytest.fixture(scope="module")
def client(experiment):
    settings, _ = experiment
    with TestClient(create_app(settings, run_queue=False)) as test_client:
        yield test_client


def _orange_pixels(png: bytes) -> int:
    pixels = matplotlib.image.imread(io.BytesIO(png))[..., :3]
    return int((np.abs(pixels - np.array([1.0, 0.498, 0.055])).max(axis=2) < 0.03).sum())


def test_history_replays_the_stored_qd_score_and_coverage(client, experiment):
    _, experiment_id = experiment
    view = client.get(f"/experiments/{experiment_id}").json()
    history = client.get(f"/experiments/{experiment_id}/figures/history.json").json()
    assert len(history["qd_score"]) == view["evaluations_done"] == 16
    assert history["qd_score"][-1] == pytest.approx(view["qd_score"])
    assert history["coverage"][-1] == pytest.approx(view["coverage"])
    assert all(b >= a for a, b in zip(history["coverage"], history["coverage"][1:]))
    assert history["iteration"] == sorted(history["iteration"]) and history["iteration"][-1] == 1


def test_cells_are_on_the_paper_scale(client, experiment):
    _, experiment_id = experiment
    data = client.get(f"/experiments/{experiment_id}/figures/cells.json").json()
    assert data["scale"] == {"label": "pibt success rate", "cmap": "viridis_r", "vmin": 0.0, "vmax": 1.0}
    archive = {cell["index"]: cell for cell in client.get(f"/experiments/{experiment_id}/archive").json()}
    assert {cell["index"] for cell in data["cells"]} == set(archive)
    for cell in data["cells"]:
        assert cell["value"] == pytest.approx(archive[cell["index"]]["per_algorithm"]["pibt"]["success_rate"])
        runs = client.get(f"/experiments/{experiment_id}/archive/{cell['index']}").json()["runs"]
        assert cell["no_solution"] == sorted({r["algorithm"] for r in runs if r["status"] == "no_solution"})
        assert cell["no_solution"] == sorted(archive[cell["index"]]["no_solution_runs"])


def test_runtime_and_difference_scales_are_fixed(experiment):
    settings, _ = experiment
    figures = ExperimentFigures(Coordinator(settings))
    single = ExperimentConfig.model_validate(tiny_config(algorithms=[{"name": "pbs", "time_limit": 7}]))
    assert figures.scale(single, [0.1]) == ColourScale("pbs mean CPU s (T = 7)", "viridis", 0.0, 7.0)
    pair = ExperimentConfig.model_validate(
        tiny_config(algorithms=[{"name": "eecbs", "time_limit": 4}, {"name": "pbs", "time_limit": 4}],
                    objective={"realization": "difference"})
    )  # fmt: skip
    scale = figures.scale(pair, [0.5, -0.2])
    assert (scale.cmap, scale.vmin, scale.vmax) == ("RdBu_r", -4.0, 4.0)
    assert scale.label == "eecbs - pbs CPU s"


def test_no_solution_cells_are_drawn_orange():
    config = ExperimentConfig.model_validate(tiny_config())
    scale = ColourScale("pbs mean CPU s", "viridis", 0.0, 20.0)

    def cells(marked: bool) -> list[CellValue]:
        return [CellValue(0, (0, 0), (80.0, 0.5), 20.0, 20.0, 1, ("pbs",) if marked else ()),
                CellValue(7, (1, 1), (100.0, 1.5), 3.0, 3.0, 2, ())]  # fmt: skip

    marked = archive_figure_png(ArchiveFigureData(config, scale, cells(True)), "t")
    plain = archive_figure_png(ArchiveFigureData(config, scale, cells(False)), "t")
    assert marked.startswith(PNG) and _orange_pixels(marked) > 500
    assert _orange_pixels(plain) == 0


def test_growth_ends_at_the_stored_raw_map(experiment):
    settings, experiment_id = experiment
    coordinator = Coordinator(settings)
    cell, evaluation = coordinator.archive(experiment_id)[0]
    stages = ExperimentFigures(coordinator).growth(experiment_id, cell.cell_index)
    labels = [label for label, _ in stages]
    assert labels == ["step 0", "step 10", "step 20", "repaired"]  # the tiny config grows 20 steps
    assert np.array_equal(stages[0][1], seed_map(16, 16))
    assert np.array_equal(stages[2][1], parse_map(evaluation.raw_map))
    assert np.array_equal(stages[3][1], parse_map(evaluation.repaired_map))


def test_figure_endpoints_give_png_and_404(client, experiment):
    _, experiment_id = experiment
    cells = [cell["index"] for cell in client.get(f"/experiments/{experiment_id}/archive").json()]
    base = f"/experiments/{experiment_id}/figures"
    for path in ("archive.png", "maps.png", "growth.png", f"growth.png?cell={cells[0]}", "history.png",
                 f"maps.png?cells={cells[0]}"):  # fmt: skip
        response = client.get(f"{base}/{path}")
        assert response.status_code == 200 and response.content.startswith(PNG), path
    assert client.get("/experiments/999/figures/archive.png").status_code == 404
    assert client.get(f"{base}/maps.png?cells=9999").status_code == 404
    assert client.get(f"{base}/growth.png?cell=9999").status_code == 404


def test_cli_figure(experiment, tmp_path):
    settings, experiment_id = experiment
    output = tmp_path / "maps.png"
    done = subprocess.run([sys.executable, "-m", "api.cli", "figure", str(experiment_id), "maps", "-o", str(output),
                           "--data-dir", str(settings.data_dir)], cwd=REPO, capture_output=True, text=True, timeout=120)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert output.read_bytes().startswith(PNG)
    missing = subprocess.run([sys.executable, "-m", "api.cli", "figure", "999", "archive", "--data-dir", str(settings.data_dir)],
                             cwd=REPO, capture_output=True, text=True, timeout=120)  # fmt: skip
    assert missing.returncode == 2 and "no experiment 999" in missing.stderr and "Traceback" not in missing.stderr
