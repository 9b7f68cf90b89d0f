"""What a result was made with: QD-MAPPER's source, the libraries that shape results, the solver files, the machine."""

from __future__ import annotations

import functools
import hashlib
import importlib.metadata
import importlib.util
import json
import os
import platform
import shutil
import subprocess
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

#: The distributions whose version can change what an experiment finds from the same
#: config and seed (the NCA's convolutions, the CMA-ES's draws, the repair's LP and
#: CP-SAT searches, numpy's random streams, the numba kernels) or how it runs (ray).
RESULT_PACKAGES = ("torch", "ribs", "numpy", "scipy", "numba", "highspy", "ortools", "ray")
#: QD-MAPPER's own packages, whose source is digested.
_SOURCE_PACKAGES = ("api", "services", "workers", "mapf", "ltf")


@dataclass(frozen=True)
class Environment:
    """One process's record of what shapes its results, and its fingerprint.

    Attributes
    ----------
    record : dict
        ``qdmapper`` (source digest, git commit where the source is a checkout),
        ``packages`` (version of each of :data:`RESULT_PACKAGES`), ``programs`` (the
        SHA-256 of every file a solver command names, by file name), ``python``,
        ``platform`` and ``cpu`` (the model, which the runtimes depend on; not the core
        count, which they do not): nothing that differs between two hosts set up alike,
        so that equal fingerprints mean equal set-ups.
    fingerprint : str
        The first 16 hex digits of the SHA-256 of ``record`` as canonical JSON.
    """

    record: dict
    fingerprint: str

    @classmethod
    def of(cls, record: dict) -> Environment:
        """The environment of ``record``, fingerprinted."""
        canonical = json.dumps(record, sort_keys=True, separators=(",", ":"))
        return cls(record, hashlib.sha256(canonical.encode()).hexdigest()[:16])


def record_differences(first: dict, second: dict) -> list[str]:
    """What differs between two records, e.g. ``["programs: pibt", "packages: numpy", "cpu"]``."""
    found = []
    for key in sorted(set(first) | set(second)):
        a, b = first.get(key), second.get(key)
        if a == b:
            continue
        if isinstance(a, dict) and isinstance(b, dict):
            names = sorted(name for name in set(a) | set(b) if a.get(name) != b.get(name))
            found.append(f"{key}: {', '.join(names)}")
        else:
            found.append(key)
    return found


def source_label(record: dict) -> str:
    """How a record names QD-MAPPER's source: ``e23566dedd`` or ``e23566dedd (modified)``, else its digest."""
    source = record.get("qdmapper", {})
    if source.get("git_commit"):
        return source["git_commit"][:10] + (" (modified)" if source.get("git_dirty") else "")
    return f"source {source.get('source_sha256', '?')[:10]}"


def current_environment(argvs: Iterable[Iterable[str]] = ()) -> Environment:
    """This process's environment, with the files named by the solver commands ``argvs``.

    Parameters
    ----------
    argvs : iterable of iterable of str
        Command lines (program and arguments); every element that names a file, or a
        program on PATH in first place, has its SHA-256 recorded (the solver binary,
        an adapter's reference build), and so does every folder it names (a policy's
        weights: the digest of its files' names and contents; a folder of more than
        :data:`_FOLDER_FILES` files or :data:`_FOLDER_BYTES` bytes is recorded as too
        large to digest rather than read).

    Returns
    -------
    Environment
        The record and its fingerprint. Digests are cached per path, size and
        modification time, so a worker pays for them once.
    """
    programs: dict[str, str] = {}
    for argv in argvs:
        for position, word in enumerate(argv):
            path = _named_path(word, first=position == 0)
            if path is not None:
                programs[path.name] = _folder_digest(path) if path.is_dir() else _digest_of(path)
    record = dict(_process_record())
    record["programs"] = dict(sorted(programs.items()))
    return Environment.of(record)


#: Limits of a folder named by a command that is digested (larger ones are not read).
_FOLDER_FILES = 1000
_FOLDER_BYTES = 2 << 30


def _named_path(word: str, first: bool) -> Path | None:
    """The file or folder ``word`` names: an existing path, or (in first place) a program on PATH."""
    if not word or word.startswith("-"):
        return None
    if os.sep not in word:
        found = shutil.which(word) if first else None
        return Path(found) if found else None
    path = Path(word)
    return path if path.is_file() or path.is_dir() else None


def _digest_of(path: Path, stat: os.stat_result | None = None) -> str:
    stat = stat or path.stat()
    return _file_digest(str(path), stat.st_size, stat.st_mtime_ns)


def _folder_digest(folder: Path) -> str:
    """SHA-256 over a folder's files (relative names and contents, in name order)."""
    files = sorted(path for path in folder.rglob("*") if path.is_file())
    stats = [path.stat() for path in files[: _FOLDER_FILES + 1]]  # one stat per file: the size, the digests' keys
    size = sum(stat.st_size for stat in stats)
    if len(files) > _FOLDER_FILES or size > _FOLDER_BYTES:
        return f"not digested: {len(files)} files, {size} bytes"
    digest = hashlib.sha256()
    for path, stat in zip(files, stats):
        digest.update(f"{path.relative_to(folder).as_posix()}\0{_digest_of(path, stat)}\0".encode())
    return digest.hexdigest()


@functools.lru_cache(maxsize=256)
def _file_digest(path: str, size: int, mtime_ns: int) -> str:
    """SHA-256 of a file (the size and time are the cache key: a rebuilt file is digested again)."""
    with open(path, "rb") as stream:
        return hashlib.file_digest(stream, "sha256").hexdigest()


@functools.lru_cache(maxsize=1)
def _process_record() -> tuple[tuple[str, object], ...]:
    """The parts of the record that cannot change while the process runs (computed once)."""
    packages = {}
    for name in RESULT_PACKAGES:
        try:
            packages[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            packages[name] = None
    return (
        ("qdmapper", _source_record()),
        ("packages", packages),
        ("python", platform.python_version()),
        ("platform", f"{platform.system()} {platform.machine()}"),
        ("cpu", cpu_model()),
    )


def _source_record() -> dict:
    """Digest of QD-MAPPER's Python source (file names and contents) and, in a git checkout, its commit."""
    digest = hashlib.sha256()
    roots = []
    for name in _SOURCE_PACKAGES:
        spec = importlib.util.find_spec(name)
        if spec is None or not spec.submodule_search_locations:
            continue
        root = Path(next(iter(spec.submodule_search_locations)))
        roots.append(root)
        for path in sorted(root.rglob("*.py")):
            digest.update(f"{name}/{path.relative_to(root).as_posix()}\0".encode())
            digest.update(path.read_bytes())
    record: dict = {"version": importlib.metadata.version("qdmapper"), "source_sha256": digest.hexdigest()}
    if roots:
        record.update(_git_state(roots[0].parent))
    return record


def _git_state(directory: Path) -> dict:
    """``git_commit`` and ``git_dirty`` (tracked files changed) of the checkout holding ``directory``; {} if none."""
    git = shutil.which("git")
    if git is None:
        return {}
    try:
        commit = subprocess.run([git, "-C", str(directory), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=10)
        if commit.returncode != 0:
            return {}
        status = subprocess.run([git, "-C", str(directory), "status", "--porcelain", "--untracked-files=no"],
                                capture_output=True, text=True, timeout=10)  # fmt: skip
    except (OSError, subprocess.TimeoutExpired):
        return {}
    return {"git_commit": commit.stdout.strip(), "git_dirty": bool(status.stdout.strip())}


def cpu_model() -> str:
    """The CPU's model name (Linux: /proc/cpuinfo), else what the platform module says."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()
