"""`qdmapper measure`: the 48 released maps land in their named cells under the paper configs."""

from pathlib import Path

import pytest

from api.cli import main
from conftest import REPO, released_maps, shared_data

# The released sets and the paper config whose measures made their archive.
RELEASED_CONFIGS = {
    "CBS": "cbs", "EECBS": "eecbs", "PBS": "pbs", "PBS_EECBS": "eecbs-vs-pbs",
    "PIBT": "pibt", "LTF": "ltf", "PIBT_LTF": "pibt-vs-ltf",
}


def measure_csv(capsys, config: Path, maps: list[Path]) -> list[list[str]]:
    assert main(["measure", "--config", str(config), *map(str, maps)]) == 0
    return [line.split(",") for line in capsys.readouterr().out.splitlines()]


def test_every_released_map_lands_in_its_named_cell(capsys):
    total = 0
    for folder, stem in RELEASED_CONFIGS.items():
        paths = [released.path for released in released_maps(folder)]
        rows = measure_csv(capsys, REPO / "configs" / "paper" / f"{stem}.yaml", paths)
        assert rows[0] == ["map", "obstacles", "tile_kl", "cell"]
        for path, row in zip(paths, rows[1:], strict=True):
            assert row[0] == str(path) and row[-1] == path.stem, (folder, row)
        total += len(paths)
    assert total == 48


def test_movingai_map_and_other_measures(capsys):
    maze = shared_data() / "movingai-mazes" / "maze512-1-0.map"
    rows = measure_csv(capsys, REPO / "configs" / "paper" / "appendix-kl-entropy.yaml", [maze])
    assert rows[0] == ["map", "tile_kl", "tile_entropy", "cell"]
    kl, entropy = float(rows[1][1]), float(rows[1][2])
    assert 0 < kl < 1.5 and 0 < entropy < 1
    assert rows[1][3] == f"{int(kl / 1.5 * 80)}_{int(entropy * 80)}"


def test_bad_input_is_a_clear_error(capsys, tmp_path):
    config = REPO / "configs" / "paper" / "pbs.yaml"
    assert main(["measure", "--config", str(config), str(tmp_path / "missing.map")]) == 2
    assert "cannot read map" in capsys.readouterr().err
    bad = tmp_path / "bad.map"
    bad.write_text("not a map\n")
    assert main(["measure", "--config", str(config), str(bad)]) == 2
    assert "cannot read map" in capsys.readouterr().err
    assert main(["measure", "--config", str(REPO / "configs" / "quick-agents-pbs.yaml"), str(bad)]) == 2
    assert "agents" in capsys.readouterr().err


@pytest.mark.parametrize("stem", ["pibt", "pbs"])
def test_the_two_references_disagree_on_released_maps(stem, capsys):
    # The reference matters: under the other one, some released maps land elsewhere.
    other = {"pibt": "PBS", "pbs": "PIBT"}[stem]
    paths = [released.path for released in released_maps(other)]
    rows = measure_csv(capsys, REPO / "configs" / "paper" / f"{stem}.yaml", paths)
    assert sum(row[-1] != path.stem for path, row in zip(paths, rows[1:])) >= 4
