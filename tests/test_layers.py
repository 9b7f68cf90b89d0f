"""The import picture: api -> services -> workers -> mapf, one way, and a worker never loads the coordinator's stack."""

import ast
from pathlib import Path

import pytest

from conftest import REPO, run_python

# Each package and the project packages it may import (besides itself).
ALLOWED = {
    "mapf": set(),
    "ltf": {"mapf"},
    "workers": {"mapf"},
    "services": {"workers", "mapf"},
    "api": {"services", "mapf"},  # mapf: the shared domain (map files) every layer may use
}
FOLDERS = {"mapf": REPO / "mapf", "ltf": REPO / "solvers" / "ltf", "workers": REPO / "workers",
           "services": REPO / "services", "api": REPO / "api"}  # fmt: skip


def imported_packages(path: Path) -> set[str]:
    """Top-level names a module imports (absolute imports; relative ones stay inside its package)."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    return names


@pytest.mark.parametrize("package", sorted(ALLOWED))
def test_imports_run_one_way(package):
    wrong = {}
    for path in sorted(FOLDERS[package].rglob("*.py")):
        reached = imported_packages(path) & (set(ALLOWED) - {package}) - ALLOWED[package]
        if reached:
            wrong[str(path.relative_to(REPO))] = sorted(reached)
    assert not wrong, f"{package} may import only {sorted(ALLOWED[package])}: {wrong}"


def test_every_module_opens_with_a_line_saying_what_it_is():
    missing = [str(path.relative_to(REPO)) for folder in FOLDERS.values() for path in sorted(folder.rglob("*.py"))
               if not ast.get_docstring(ast.parse(path.read_text()))]  # fmt: skip
    assert not missing, missing


def test_a_worker_loads_neither_the_database_nor_the_api():
    probe = ("import sys, workers, workers.adapters, workers.repair, workers.instances, workers.measures; "
             "print(sorted(m for m in ('sqlalchemy', 'alembic', 'fastapi', 'ribs', 'services', 'api') if m in sys.modules))")  # fmt: skip
    done = run_python(probe)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]", done.stdout


def test_the_command_lines_http_commands_start_without_the_service():
    # `qdmapper status` took 11 s when the package's face imported the app (torch, pyribs, numba): now about 1 s.
    # `qdmapper submit` took 11 s too: it validated the config here; the server does it now.
    probe = ("import sys; from api.cli import build_parser, main; "
             "[build_parser().parse_args(argv) for argv in (['status'], ['status', '7'], ['cancel', '7'])]; "
             "assert main(['submit', 'configs/quick.yaml', '--url', 'http://127.0.0.1:9', '--wait-for-server', '0']) == 2; "
             "print(sorted(m for m in ('services', 'torch', 'ribs', 'sqlalchemy', 'fastapi') if m in sys.modules))")  # fmt: skip
    done = run_python(probe)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]", done.stdout


def test_imports_are_absolute():
    relative = [str(path.relative_to(REPO)) for folder in FOLDERS.values() for path in sorted(folder.rglob("*.py"))
                if any(isinstance(node, ast.ImportFrom) and node.level for node in ast.walk(ast.parse(path.read_text())))]  # fmt: skip
    assert not relative, relative


def test_no_task_is_cancelled_in_ray():
    """ray.cancel of a task finishing at that moment ends the coordinator (Ray 2.61: "Tried to complete task
    that was not pending", exit code 1; a CI run died of it): jobs stop through services' TaskWindow instead."""
    calls = []
    for package in ("services", "workers", "api"):
        for path in sorted(FOLDERS[package].rglob("*.py")):
            for node in ast.walk(ast.parse(path.read_text(), str(path))):
                if isinstance(node, ast.Attribute) and node.attr == "cancel" and getattr(node.value, "id", None) == "ray":
                    calls.append(f"{path.relative_to(REPO)}:{node.lineno}")
    assert calls == []
