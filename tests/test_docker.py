"""Static checks of docker/ (no Docker engine here): each RUN step has the files it uses, Ray stays authenticated."""

import re
import tomllib
from pathlib import Path

import pytest
import yaml

from conftest import REPO

DOCKERFILES = sorted((REPO / "docker").glob("*.Dockerfile"))


def dockerfile_steps(path: Path) -> list[tuple[str, str]]:
    """(instruction, arguments) of a Dockerfile, continuation lines joined, comments dropped."""
    text = re.sub(r"\\\n", " ", path.read_text())
    steps = []
    for line in text.splitlines():
        line = line.strip()
        if line and not line.startswith("#"):
            instruction, _, arguments = line.partition(" ")
            steps.append((instruction.upper(), arguments.strip()))
    return steps


def copied_sources(arguments: str) -> list[str]:
    """The repository paths a COPY step brings in (every word but the destination)."""
    words = [word for word in arguments.split() if not word.startswith("--")]
    return [word.rstrip("/") for word in words[:-1]]


def make_target_paths(target: str) -> set[str]:
    """Top-level repository entries the Makefile's recipe for ``target`` names (variables expanded)."""
    makefile = (REPO / "Makefile").read_text()
    variables = dict(re.findall(r"^(\w+)\s*:?=\s*(.+)$", makefile, flags=re.M))
    match = re.search(rf"^{re.escape(target)}:.*\n((?:\t.*\n?)+)", makefile, flags=re.M)
    assert match, f"the Makefile has no target {target!r}"
    recipe = re.sub(r"\$\((\w+)\)", lambda m: variables.get(m.group(1), ""), match.group(1))
    top_level = {entry.name for entry in REPO.iterdir() if not entry.name.startswith(".")}
    words = {word.split("/")[0] for word in re.findall(r"[\w./-]+", recipe)}
    return {"Makefile"} | (words & top_level)


def pip_install_paths() -> set[str]:
    """What `pip install .` reads: pyproject.toml and the package folders it lists."""
    project = tomllib.loads((REPO / "pyproject.toml").read_text())
    find = project["tool"]["setuptools"]["packages"]["find"]
    needed = {"pyproject.toml"}
    for root in find["where"]:
        for pattern in find["include"]:
            name = pattern.rstrip("*")
            folder = REPO / root / name
            if folder.is_dir():
                needed.add(str(Path(root, name)).split("/")[0] if root != "." else name)
    return needed


def run_step_needs(command: str) -> set[str]:
    """The repository paths a RUN command uses: make targets' files, pip's project files, named paths."""
    needs: set[str] = set()
    for target in re.findall(r"(?:^|&&|;|\|\|)\s*make\s+([\w-]+)", command):
        needs |= make_target_paths(target)
    if re.search(r"pip install[^&;]*\s(-e\s+)?\.(\s|$)", command):
        needs |= pip_install_paths()
    for options in re.findall(r"pip install([^&;]*)", command):
        needs |= set(re.findall(r"\s-[cr]\s+(\S+)", options))  # constraints and requirements files
    return needs


def covered(path: str, sources: set[str]) -> bool:
    """True when ``path`` is one of the copied sources or lies under one."""
    return any(path == source or path.startswith(source + "/") or source == "." for source in sources)


@pytest.mark.parametrize("dockerfile", DOCKERFILES, ids=lambda p: p.name)
def test_every_run_step_has_the_files_it_uses(dockerfile: Path) -> None:
    sources: set[str] = set()
    for instruction, arguments in dockerfile_steps(dockerfile):
        if instruction == "COPY":
            for source in copied_sources(arguments):
                assert (REPO / source).exists(), f"{dockerfile.name}: COPY of missing {source}"
                sources.add(source)
        elif instruction == "RUN":
            missing = sorted(need for need in run_step_needs(arguments) if not covered(need, sources))
            assert not missing, f"{dockerfile.name}: `RUN {arguments[:60]}...` uses {missing}, never copied before it"


def test_the_check_catches_a_missing_makefile(tmp_path: Path) -> None:
    broken = tmp_path / "broken.Dockerfile"
    broken.write_text("FROM python:3.11-slim\nCOPY pyproject.toml ./\nCOPY solvers solvers\nRUN make solvers\n")
    steps = dockerfile_steps(broken)
    sources = {source for instruction, arguments in steps if instruction == "COPY" for source in copied_sources(arguments)}
    needs = run_step_needs(steps[-1][1])
    assert "Makefile" in needs and not covered("Makefile", sources)


def test_compose_keeps_ray_authenticated_and_the_api_on_loopback() -> None:
    compose = yaml.safe_load((REPO / "docker" / "compose.yaml").read_text())
    assert "ray_token" in compose["secrets"]
    for name, service in compose["services"].items():
        assert "ray_token" in service.get("secrets", []), f"service {name} gets no Ray token"
        for port in service.get("ports", []):
            assert str(port).startswith("127.0.0.1:"), f"service {name} publishes {port} beyond loopback"
    for dockerfile in DOCKERFILES:
        text = dockerfile.read_text()
        assert "RAY_AUTH_MODE=disabled" not in text, f"{dockerfile.name} turns Ray's authentication off"
        assert "RAY_AUTH_TOKEN_PATH=/run/secrets/ray_token" in text, f"{dockerfile.name} does not read the token"


@pytest.mark.parametrize("dockerfile", DOCKERFILES, ids=lambda p: p.name)
def test_images_run_as_an_unprivileged_user_and_expose_no_ray_port(dockerfile: Path) -> None:
    steps = dockerfile_steps(dockerfile)
    users = [arguments.strip() for instruction, arguments in steps if instruction == "USER"]
    assert users and users[-1] not in ("root", "0"), f"{dockerfile.name} runs as root"
    exposed = " ".join(arguments for instruction, arguments in steps if instruction == "EXPOSE").split()
    assert not any(port.split("/")[0] in ("6379", "6380", "6381") for port in exposed), f"{dockerfile.name} exposes {exposed}"
