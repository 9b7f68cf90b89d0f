"""Server-side settings: where data, solvers and Ray are (environment, never HTTP)."""

import os
from pathlib import Path
from typing import ClassVar

from pydantic import BaseModel, Field

_REPO_ROOT = Path(__file__).resolve().parents[1]


class Settings(BaseModel):
    """Where a coordinator keeps its files and finds its solvers.

    Attributes
    ----------
    data_dir : Path
        SQLite file, checkpoints and exported files live here.
    solver_dir : Path
        Directory holding the compiled solver binaries.
    ray_address : str | None
        Address of an existing Ray cluster; None starts a local one.
    num_cpus : int
        CPUs of the local Ray (ignored when joining a cluster).
    solvers_file : Path | None
        YAML file registering further solvers (server-side only).
    ltf_weights : Path | None
        Folder of a Learn-to-Follow checkpoint (config.json + .pth).
    reference_maps : Path | None
        Folder of `.map` files for the KL measures' reference (e.g. the MovingAI maze
        maps); None uses the perfect mazes the project generates itself.
    cache_dir : Path
        Derived data shared by all experiments (the generated maze reference).
    database : str | None
        SQLAlchemy URL of the database; None is the SQLite file ``qdmapper.db`` in
        ``data_dir``.
    disk_reserve : int
        Bytes the disk of ``data_dir`` keeps free beyond what a submitted experiment
        and the queued and running ones may store (``ExperimentConfig.stored_bytes``);
        a submission that would leave less is refused.
    """

    data_dir: Path = Field(default_factory=lambda: Path("qdmapper-data"))
    solver_dir: Path = _REPO_ROOT / "solvers" / "build" / "bin"
    ray_address: str | None = None
    num_cpus: int = Field(default_factory=lambda: os.cpu_count() or 1, ge=1)
    solvers_file: Path | None = None
    ltf_weights: Path | None = None
    reference_maps: Path | None = None
    database: str | None = None
    disk_reserve: int = Field(2**30, ge=0)
    cache_dir: Path = Field(default_factory=lambda: Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "qdmapper")

    #: The environment variable each field is read from by :meth:`from_env`.
    VARIABLES: ClassVar[dict[str, str]] = {
        "data_dir": "QDMAPPER_DATA_DIR",
        "solver_dir": "QDMAPPER_SOLVER_DIR",
        "ray_address": "QDMAPPER_RAY_ADDRESS",
        "num_cpus": "QDMAPPER_NUM_CPUS",
        "solvers_file": "QDMAPPER_SOLVERS_FILE",
        "cache_dir": "QDMAPPER_CACHE_DIR",
        "ltf_weights": "QDMAPPER_LTF_WEIGHTS",
        "reference_maps": "QDMAPPER_REFERENCE_MAPS",
        "database": "QDMAPPER_DATABASE_URL",
        "disk_reserve": "QDMAPPER_DISK_RESERVE",
    }

    @property
    def database_url(self) -> str:
        """SQLAlchemy URL of the database (by default the SQLite file in the data directory)."""
        return self.database or f"sqlite:///{(self.data_dir / 'qdmapper.db').resolve()}"

    @property
    def checkpoint_dir(self) -> Path:
        """Directory of the per-experiment scheduler checkpoints."""
        return self.data_dir / "checkpoints"

    @classmethod
    def from_env(cls, **overrides) -> "Settings":
        """Settings from QDMAPPER_* environment variables, then explicit overrides."""
        values: dict = {}
        for field, variable in cls.VARIABLES.items():
            if os.environ.get(variable):
                values[field] = os.environ[variable]
        values.update({k: v for k, v in overrides.items() if v is not None})
        return cls.model_validate(values)
