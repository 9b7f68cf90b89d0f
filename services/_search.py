"""The quality-diversity search with pyribs (CMA-MAE or CMA-ME), its archives, and atomic checkpoints."""

import os
import pickle
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import ribs
from ribs.archives import GridArchive
from ribs.emitters import EvolutionStrategyEmitter

from services._config import ExperimentConfig, MeasureSpec
from services._es_kernels import cache_es_kernels

# The emitter settings of each search algorithm (see SearchSpec): ranker, selection
# rule, restart rule. "2imp" is pyribs 0.4's ImprovementEmitter ranking (new cells
# first, then by improvement); "imp" is CMA-MAE's improvement ranking.
_EMITTER_RULES = {
    # cma-mae as the parent work ran it (the NCA environment-generation code): restart on no improvement.
    "cma-mae": {"ranker": "imp", "selection_rule": "mu", "restart_rule": "no_improvement"},
    "cma-me": {"ranker": "2imp", "selection_rule": "filter", "restart_rule": "no_improvement"},
}
# Ranking value of a failed evaluation: far below every real improvement, so it is never
# chosen as a parent while any real solution is; not the float minimum, whose distance
# to a real value overflows when the CMA-ES stop check squares it.
_FAILED_VALUE = -1e150


@dataclass(frozen=True)
class ClippingSummary:
    """How many maps lay beyond an edge of the archive's measure ranges.

    Such maps are stored in the edge cell (as in the paper's archives) with their true
    measures.

    Attributes
    ----------
    maps : int
        Maps counted.
    clipped : int
        Maps with at least one measure outside its [low, high].
    share : float
        clipped / maps (0 with no maps).
    per_measure : dict[str, float]
        For each measure, the share of maps outside its range.
    """

    maps: int
    clipped: int
    share: float
    per_measure: dict[str, float]


def clipping_summary(measures: list[MeasureSpec], values: np.ndarray) -> ClippingSummary:
    """The share of maps whose measures fall outside the archive ranges.

    Parameters
    ----------
    measures : list[MeasureSpec]
        The config's ``measures`` (names and ranges).
    values : np.ndarray
        (maps, len(measures)) true measure values, e.g. the stored measures of the
        archive's elites or of every successful evaluation.
    """
    values = np.asarray(values, dtype=np.float64).reshape(-1, len(measures))
    low = np.array([m.low for m in measures])
    high = np.array([m.high for m in measures])
    outside = (values < low) | (values > high)
    maps = int(values.shape[0])
    clipped = int(outside.any(axis=1).sum())
    per_measure = {m.name: float(outside[:, i].mean()) if maps else 0.0 for i, m in enumerate(measures)}
    return ClippingSummary(maps, clipped, clipped / maps if maps else 0.0, per_measure)


def grid_archive(config: ExperimentConfig, solution_dim: int, **options) -> GridArchive:
    """A GridArchive over the config's measures (``options`` go to GridArchive).

    pyribs indexes a value beyond an edge into the edge cell and stores it unchanged.
    """
    return GridArchive(
        solution_dim=solution_dim,
        dims=[m.bins for m in config.measures],
        ranges=[(m.low, m.high) for m in config.measures],
        seed=config.seed,
        solution_dtype=np.float32,
        **options,
    )


def archive_cells(config: ExperimentConfig, values: np.ndarray) -> np.ndarray:
    """Grid indices (maps, len(measures)) of the archive cells the measure rows fall in."""
    archive = grid_archive(config, 1)
    return archive.int_to_grid_index(archive.index_of(np.atleast_2d(values)))


@dataclass(frozen=True)
class ArchiveStats:
    """Summary of the result archive, as plain floats.

    ``clipped`` counts the elites stored in an edge cell from beyond the edge;
    ``evaluated_clipped`` all successful maps told so far.
    """

    cells: int
    filled: int
    coverage: float
    qd_score: float
    best_objective: float | None
    clipped: ClippingSummary
    evaluated_clipped: ClippingSummary


class MapSearch:
    """CMA-MAE or CMA-ME over NCA parameter vectors (``config.search.algorithm``).

    The emitters' archive drives the search: a soft archive (learning rate < 1,
    threshold_min) for CMA-MAE, a plain elitist one for CMA-ME. A separate result
    archive (elitist) keeps the true elites with their evaluation ids. Failed
    evaluations never enter either archive: the emitters see them as not added, ranked
    below every real solution.

    Parameters
    ----------
    config : ExperimentConfig
        The experiment; its search and measures sections shape the archives.
    solution_dim : int
        Length of a parameter vector.
    """

    def __init__(self, config: ExperimentConfig, solution_dim: int) -> None:
        cache_es_kernels()  # before the strategies' first ask: compiled once per machine, not per process
        search = config.search
        self._measures = list(config.measures)
        self._ranges = np.array([(m.low, m.high) for m in config.measures], dtype=np.float64)
        offset = search.threshold_min if search.algorithm == "cma-mae" else 0.0
        if search.algorithm == "cma-mae":
            soft = {"learning_rate": search.learning_rate, "threshold_min": search.threshold_min}
            self.archive = grid_archive(config, solution_dim, qd_score_offset=offset, **soft)
        else:
            self.archive = grid_archive(config, solution_dim)
        self.result_archive = grid_archive(
            config, solution_dim, qd_score_offset=offset, extra_fields={"evaluation_id": ((), np.int64)}
        )
        rules = _EMITTER_RULES[search.algorithm]
        self.emitters = [
            EvolutionStrategyEmitter(
                self.archive,
                x0=np.zeros(solution_dim),
                sigma0=search.sigma0,
                es=search.es,
                batch_size=search.batch_size,
                seed=config.seed * 1000 + index,
                **rules,
            )
            for index in range(search.emitters)
        ]
        self._pending: list[np.ndarray | None] = [None] * len(self.emitters)
        self._told = [0] * len(self.emitters)
        self._evaluated_outside = np.zeros(len(self._measures), dtype=np.int64)
        self._evaluated_any_outside = 0
        self._evaluated = 0

    @property
    def iteration(self) -> int:
        """Rounds told to every emitter (the batches of round ``iteration`` are under way)."""
        return min(self._told)

    def batches_told(self, emitter: int) -> int:
        """How many batches ``emitter`` has been told; its asked batch has this number."""
        return self._told[emitter]

    def pending(self, emitter: int) -> np.ndarray | None:
        """The batch ``emitter`` was asked and not yet told, or None."""
        return self._pending[emitter]

    def next_to_tell(self) -> int:
        """The emitter whose batch must be told next.

        Batches are told in one fixed order, round by round and emitter by emitter
        within a round, so the archives and every emitter's state are the same however
        the evaluations interleave; an emitter asks its next batch as soon as it is
        told, so the others' slow maps stall it by at most one round.
        """
        return sum(self._told) % len(self.emitters)

    def ask_emitter(self, emitter: int) -> np.ndarray:
        """The next batch of one emitter, shape (batch_size, dim).

        Asking again before that emitter is told is an error (its state would move on).
        """
        if self._pending[emitter] is not None:
            raise RuntimeError(f"emitter {emitter} asked twice without a tell")
        self._pending[emitter] = self.emitters[emitter].ask()
        return self._pending[emitter]

    def tell_emitter(self, emitter: int, objectives: np.ndarray, measures: np.ndarray, succeeded: np.ndarray,
                     evaluation_ids: np.ndarray) -> None:
        """Report one emitter's asked batch; failed entries may hold NaN objective and measures.

        Only the emitter :meth:`next_to_tell` names may be told. Measures beyond a range
        go to the edge cell and are stored as they are.
        """
        solutions = self._pending[emitter]
        if solutions is None:
            raise RuntimeError(f"emitter {emitter} told without an ask")
        if emitter != self.next_to_tell():
            raise RuntimeError(f"emitter {emitter} told out of turn: emitter {self.next_to_tell()} is next")
        succeeded = np.asarray(succeeded, dtype=bool)
        if succeeded.shape != (len(solutions),):
            raise ValueError(f"told {succeeded.shape[0]} results, asked {len(solutions)}")
        objectives = np.asarray(objectives, dtype=np.float64)
        measures = np.asarray(measures, dtype=np.float64)
        # Emitters check every value is finite; a failed entry's values never matter.
        objectives = np.where(succeeded, objectives, 0.0)
        measures = np.where(succeeded[:, None], measures, self._ranges[:, 0])
        status = np.zeros(len(solutions), dtype=np.int32)
        value = np.full(len(solutions), _FAILED_VALUE)
        if succeeded.any():
            added = self.archive.add(solutions[succeeded], objectives[succeeded], measures[succeeded])
            status[succeeded] = added["status"]
            value[succeeded] = added["value"]
            self.result_archive.add(
                solutions[succeeded],
                objectives[succeeded],
                measures[succeeded],
                evaluation_id=np.asarray(evaluation_ids)[succeeded],
            )
            self._count_clipped(measures[succeeded])
        # While nothing has ever entered the archive there is nothing to learn from and
        # no elite to restart from (pyribs would raise): the emitter draws afresh.
        if len(self.archive):
            self.emitters[emitter].tell(solutions, objectives, measures, {"status": status, "value": value})
        self._pending[emitter] = None
        self._told[emitter] += 1

    def ask(self) -> np.ndarray:
        """Every emitter's next batch, concatenated: shape (emitters * batch, dim)."""
        if any(batch is not None for batch in self._pending):
            raise RuntimeError("ask() called twice without tell()")
        return np.concatenate([self.ask_emitter(index) for index in range(len(self.emitters))])

    def tell(self, solutions: np.ndarray, objectives: np.ndarray, measures: np.ndarray,
             succeeded: np.ndarray, evaluation_ids: np.ndarray) -> None:
        """Report a whole :meth:`ask` batch, emitter by emitter in order."""
        if any(batch is None for batch in self._pending):
            raise RuntimeError("tell() called without ask()")
        asked = np.concatenate(self._pending)
        if np.asarray(solutions).shape != asked.shape:
            raise ValueError(f"told {np.asarray(solutions).shape[0]} solutions, asked {asked.shape[0]}")
        start = 0
        for index, batch in enumerate(list(self._pending)):
            part = slice(start, start + len(batch))
            self.tell_emitter(index, objectives[part], measures[part], succeeded[part], np.asarray(evaluation_ids)[part])
            start = part.stop

    def __setstate__(self, state: dict) -> None:
        # Checkpoints saved before per-emitter tells hold a round count and no asked batch.
        if "_told" not in state and "iteration" in state:
            rounds = state.pop("iteration")
            state.pop("_asked", None)
            state["_told"] = [rounds] * len(state["emitters"])
            state["_pending"] = [None] * len(state["emitters"])
        self.__dict__.update(state)

    def _count_clipped(self, measures: np.ndarray) -> None:
        outside = (measures < self._ranges[:, 0]) | (measures > self._ranges[:, 1])
        self._evaluated += len(measures)
        self._evaluated_any_outside += int(outside.any(axis=1).sum())
        self._evaluated_outside += outside.sum(axis=0)

    def stats(self) -> ArchiveStats:
        """Coverage, QD score, best objective and clipped shares of the result archive."""
        stats = self.result_archive.stats
        best = None if stats.obj_max is None else float(stats.obj_max)
        n = self._evaluated
        evaluated = ClippingSummary(
            n,
            self._evaluated_any_outside,
            self._evaluated_any_outside / n if n else 0.0,
            {m.name: float(self._evaluated_outside[i] / n) if n else 0.0 for i, m in enumerate(self._measures)},
        )
        return ArchiveStats(
            cells=int(self.result_archive.cells),
            filled=int(stats.num_elites),
            coverage=float(stats.coverage),
            qd_score=float(stats.qd_score),
            best_objective=best,
            clipped=clipping_summary(self._measures, self.elites()["measures"]),
            evaluated_clipped=evaluated,
        )

    def elites(self) -> dict[str, np.ndarray]:
        """The result archive's elites: index, objective, measures (true values), evaluation_id."""
        return self.result_archive.data(["index", "objective", "measures", "evaluation_id"])

    def save(self, path: Path) -> None:
        """Pickle the whole search, asked batches included, atomically (temp file, fsync, rename)."""
        path = Path(path)
        temp = path.with_suffix(path.suffix + ".tmp")
        with open(temp, "wb") as stream:
            pickle.dump({"ribs_version": ribs.__version__, "search": self}, stream, protocol=pickle.HIGHEST_PROTOCOL)
            stream.flush()
            os.fsync(stream.fileno())
        os.replace(temp, path)

    @staticmethod
    def load(path: Path) -> "MapSearch":
        """Restore a search saved by :meth:`save`."""
        with open(path, "rb") as stream:
            payload = pickle.load(stream)
        if payload["ribs_version"] != ribs.__version__:
            raise RuntimeError(f"checkpoint from ribs {payload['ribs_version']}, running {ribs.__version__}")
        search = payload["search"]
        if not hasattr(search, "emitters"):
            raise RuntimeError("checkpoint from an older QD-MAPPER search (a pyribs Scheduler); start the experiment anew")
        return search
