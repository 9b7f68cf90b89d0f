"""Runs the C++ component tests of the pbs, eecbs and lacam3 solvers (registered with ctest)."""

import subprocess

import pytest

from conftest import solver_binary


@pytest.mark.parametrize("name", ["pbs_test", "eecbs_test", "lacam3_test"])
def test_component_checks_pass(name: str) -> None:
    proc = subprocess.run([str(solver_binary(name))], capture_output=True, text=True, timeout=60, check=False)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "FAIL" not in proc.stdout
    assert "checks passed" in proc.stdout
