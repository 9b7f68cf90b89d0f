"""The solver output contract (solvers/README.md) as a pydantic model, and its two path forms."""

from enum import Enum
from typing import Annotated

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from mapf._validator import stack_paths

# Move letters of the compact path form, in the code order used below: wait, up (y - 1),
# down (y + 1), left (x - 1), right (x + 1).
_MOVE_LETTERS = b"wudlr"
_MOVE_ROW = np.array([0, -1, 1, 0, 0], dtype=np.int32)
_MOVE_COL = np.array([0, 0, 0, -1, 1], dtype=np.int32)


#: A cell coordinate: grids are far smaller, and int32 keeps a wild value from
#: overflowing the arrays built from it.
Coordinate = Annotated[int, Field(ge=-(2**31), lt=2**31)]
#: A JSON number of seconds, never NaN or infinite.
Seconds = Annotated[float, Field(ge=0, allow_inf_nan=False)]


def _move_codes() -> np.ndarray:
    """Byte -> move code (index into _MOVE_ROW/_MOVE_COL), -1 for any other byte."""
    table = np.full(256, -1, dtype=np.int8)
    table[np.frombuffer(_MOVE_LETTERS, dtype=np.uint8)] = np.arange(len(_MOVE_LETTERS), dtype=np.int8)
    return table


class SolverStatus(str, Enum):
    """How a solver run ended."""

    SOLVED = "solved"
    TIMEOUT = "timeout"
    NO_SOLUTION = "no_solution"
    MAKESPAN_LIMIT = "makespan_limit"
    ERROR = "error"


class PathMoves(BaseModel):
    """The compact path form: per agent a start [x, y] and one move letter per timestep."""

    model_config = ConfigDict(extra="forbid")
    starts: list[tuple[Coordinate, Coordinate]]
    moves: list[str]

    def positions_row_col(self) -> np.ndarray:
        """(row, col) of every agent at every timestep, shape (horizon, agents, 2).

        Raises
        ------
        ValueError
            When starts and moves differ in number or a move is not one of ``wudlr``.
        """
        if len(self.starts) != len(self.moves):
            raise ValueError(f"{len(self.starts)} starts but {len(self.moves)} move strings")
        agents = len(self.moves)
        lengths = np.fromiter((len(text) for text in self.moves), dtype=np.int64, count=agents)
        steps = int(lengths.max()) if agents else 0
        try:
            letters = np.frombuffer("".join(self.moves).encode("ascii"), dtype=np.uint8)
        except UnicodeEncodeError as error:
            raise ValueError(f"a move string has a non-ASCII character at {error.start}") from None
        codes = _move_codes()[letters]
        bad = np.flatnonzero(codes < 0)
        if bad.size:
            agent = int(np.searchsorted(np.cumsum(lengths), bad[0], side="right"))
            raise ValueError(f"agent {agent} has move {chr(letters[bad[0]])!r}; moves are letters of 'wudlr'")
        # Agents whose moves end early wait (code 0) until the longest string ends; the
        # boolean mask fills agent by agent, the order of the joined strings.
        grid = np.zeros((agents, steps), dtype=np.int8)
        grid[np.arange(steps)[None, :] < lengths[:, None]] = codes
        positions = np.empty((steps + 1, agents, 2), dtype=np.int64)
        start = np.asarray(self.starts, dtype=np.int64).reshape(agents, 2)
        positions[0, :, 0], positions[0, :, 1] = start[:, 1], start[:, 0]
        np.cumsum(_MOVE_ROW[grid.T], axis=0, out=positions[1:, :, 0])
        np.cumsum(_MOVE_COL[grid.T], axis=0, out=positions[1:, :, 1])
        positions[1:] += positions[0]
        return positions


class SolverResult(BaseModel):
    """The JSON object a solver writes to its ``--output`` file.

    Paths come in one of two forms: ``paths`` (readable lists of [x, y]) or
    ``path_moves`` (compact, what built-in solvers write under ``--path-format moves``).
    No number is NaN or infinite; read a solver's file with :meth:`from_output`, which
    also takes types strictly (a number in quotes is an error, not a number).
    """

    solver: str
    status: SolverStatus
    message: str = ""
    num_agents: int = Field(ge=0)
    cpu_seconds: Seconds
    first_solution_cpu_seconds: Seconds | None = None
    soc: int | None = None
    makespan: int | None = None
    agents_at_goal: int = Field(ge=0)
    lower_bound: int | None = None
    counters: dict[str, int] = Field(default_factory=dict)
    paths: list[list[tuple[Coordinate, Coordinate]]] | None = None
    path_moves: PathMoves | None = None
    startup_cpu_seconds: Seconds | None = None

    @classmethod
    def from_output(cls, data: bytes | str) -> "SolverResult":
        """A solver's output file, as the contract has it: JSON with strict types.

        Raises
        ------
        pydantic.ValidationError
            When the file is not such a JSON object.
        """
        return cls.model_validate_json(data, strict=True)

    @model_validator(mode="after")
    def _one_path_form(self) -> "SolverResult":
        if self.paths is not None and self.path_moves is not None:
            raise ValueError("give paths or path_moves, not both")
        return self

    def has_paths(self) -> bool:
        """True when the result carries paths in either form."""
        return self.paths is not None or self.path_moves is not None

    def last_timestep(self) -> int:
        """The last timestep any path reaches (0 without paths), read before building arrays."""
        if self.path_moves is not None:
            return max(map(len, self.path_moves.moves), default=0)
        return max((len(path) - 1 for path in self.paths or ()), default=0)

    def positions_row_col(self) -> np.ndarray | None:
        """(row, col) of every agent at every timestep, shape (horizon, agents, 2), or None.

        Raises
        ------
        ValueError
            When the paths are malformed (an empty path, a bad move letter).
        """
        if self.path_moves is not None:
            return self.path_moves.positions_row_col()
        if self.paths is None:
            return None
        return stack_paths(self.paths)[:, :, ::-1] if self.paths else np.zeros((1, 0, 2), dtype=np.int64)

    def paths_row_col(self) -> list[np.ndarray] | None:
        """Paths converted from the file's [x, y] to (row, col) arrays of shape (length, 2)."""
        if self.path_moves is not None:
            positions = self.path_moves.positions_row_col()
            lengths = [len(text) + 1 for text in self.path_moves.moves]
            return [positions[:length, agent] for agent, length in enumerate(lengths)]
        if self.paths is None:
            return None
        return [np.asarray(path, dtype=np.int64).reshape(-1, 2)[:, ::-1] for path in self.paths]
