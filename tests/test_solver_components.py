"""Runs the C++ component tests of the pbs, eecbs and lacam3 solvers (registered with ctest)."""

import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
BIN = REPO / "solvers" / "build" / "bin"
BUILD_COMMAND = "cmake -S solvers -B solvers/build && cmake --build solvers/build -j2"


@pytest.mark.parametrize("name", ["pbs_test", "eecbs_test", "lacam3_test"])
def test_component_checks_pass(name: str) -> None:
    binary = BIN / name
    if not binary.is_file():
        pytest.fail(f"{binary} is missing; build it from {REPO} with: {BUILD_COMMAND}")
    proc = subprocess.run([str(binary)], capture_output=True, text=True, timeout=60, check=False)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "FAIL" not in proc.stdout
    assert "checks passed" in proc.stdout
