"""Users' own solvers: registered server-side (a solvers file), run like the built-in ones."""

import pytest
import yaml

from conftest import SOLVER_DIR, solver_binary
from services import Coordinator, ExperimentConfig, Settings
from services._algorithms import load_solvers_file
from tiny_config import tiny_config


def _write(tmp_path, entries):
    path = tmp_path / "solvers.yaml"
    path.write_text(yaml.safe_dump({"solvers": entries}))
    return path


def test_a_contract_binary_registered_server_side_runs_an_experiment(tmp_path, ray_cluster):
    pibt = str(solver_binary("pibt"))
    solvers = _write(tmp_path, [{"name": "my-pibt", "program": [pibt], "metric": "rsr", "description": "my build"}])
    coordinator = Coordinator(Settings(data_dir=tmp_path / "data", solver_dir=SOLVER_DIR, solvers_file=solvers))
    assert coordinator.registry.problem("my-pibt") is None
    config = ExperimentConfig.model_validate(tiny_config(evaluations=8, algorithms=[{"name": "my-pibt", "time_limit": 5}]))
    row = coordinator.run_in_process(config, export=False)
    assert row.status.value == "done", row.error
    (cell, evaluation), *_ = coordinator.archive(row.id)
    runs = coordinator.runs(evaluation)
    assert {run.algorithm for run in runs} == {"my-pibt"} and all(run.status != "failed" for run in runs)


def test_adapter_entries_check_their_binary(tmp_path):
    missing = tmp_path / "EECBS" / "eecbs"
    entry = {"name": "ref-eecbs", "adapter": {"kind": "eecbs", "binary": str(missing)}, "metric": "runtime"}
    (info,) = load_solvers_file(_write(tmp_path, [entry]))
    coordinator = Coordinator(Settings(data_dir=tmp_path / "data", solvers_file=tmp_path / "solvers.yaml"))
    assert "does not exist" in coordinator.registry.problem("ref-eecbs")
    assert coordinator.registry.executable("ref-eecbs")[-3:-1] == ["--binary", str(missing)]


@pytest.mark.parametrize(
    ("entry", "message"),
    [
        ({"name": "pibt", "program": ["/bin/true"], "metric": "rsr"}, "already taken"),
        ({"name": "rel", "program": ["bin/solver"], "metric": "rsr"}, "absolute"),
        ({"name": "both", "program": ["/bin/true"], "adapter": {"kind": "pbs", "binary": "/x"}, "metric": "rsr"}, "exactly one"),
        ({"name": "odd", "adapter": {"kind": "mystery", "binary": "/x"}, "metric": "rsr"}, "kind"),
        ({"name": "m", "program": ["/bin/true"], "metric": "speed"}, "metric"),
    ],
)
def test_bad_solver_entries_are_refused_with_a_reason(tmp_path, entry, message):
    with pytest.raises(ValueError, match=message):
        load_solvers_file(_write(tmp_path, [entry]))
