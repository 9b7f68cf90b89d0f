"""The solver output contract (solvers/README.md) as a pydantic model."""

from enum import Enum

import numpy as np

from pydantic import BaseModel, Field


class SolverStatus(str, Enum):
    """How a solver run ended."""

    SOLVED = "solved"
    TIMEOUT = "timeout"
    NO_SOLUTION = "no_solution"
    MAKESPAN_LIMIT = "makespan_limit"
    ERROR = "error"


class SolverResult(BaseModel):
    """The JSON object a solver writes to its ``--output`` file."""

    solver: str
    status: SolverStatus
    message: str = ""
    num_agents: int = Field(ge=0)
    cpu_seconds: float = Field(ge=0)
    first_solution_cpu_seconds: float | None = None
    soc: int | None = None
    makespan: int | None = None
    agents_at_goal: int = Field(ge=0)
    lower_bound: int | None = None
    counters: dict[str, int] = Field(default_factory=dict)
    paths: list[list[tuple[int, int]]] | None = None

    def paths_row_col(self) -> list[np.ndarray] | None:
        """Paths converted from the file's [x, y] to (row, col) arrays of shape (length, 2)."""
        if self.paths is None:
            return None
        return [np.asarray(path, dtype=np.int64).reshape(-1, 2)[:, ::-1] for path in self.paths]
