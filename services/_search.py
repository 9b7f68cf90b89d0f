"""CMA-MAE with pyribs: the scheduler, its result archive, and atomic checkpoints."""

import os
import pickle
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import ribs
from ribs.archives import GridArchive
from ribs.emitters import EvolutionStrategyEmitter
from ribs.schedulers import Scheduler

from services._config import ExperimentConfig


@dataclass(frozen=True)
class ArchiveStats:
    """Summary of the result archive, as plain floats."""

    cells: int
    filled: int
    coverage: float
    qd_score: float
    best_objective: float | None


class MapSearch:
    """CMA-MAE over NCA parameter vectors.

    The main archive (learning rate < 1, threshold_min) drives the emitters; a separate
    result archive (learning rate 1) keeps the true elites. Failed evaluations are told
    to the scheduler as below threshold (never added) and never enter the result archive.

    Parameters
    ----------
    config : ExperimentConfig
        The experiment; its search and measures sections shape the archives.
    solution_dim : int
        Length of a parameter vector.
    """

    def __init__(self, config: ExperimentConfig, solution_dim: int) -> None:
        search = config.search
        dims = [m.bins for m in config.measures]
        ranges = [(m.low, m.high) for m in config.measures]
        self._threshold_min = search.threshold_min
        self._ranges = np.asarray(ranges, dtype=np.float64)
        self.archive = GridArchive(
            solution_dim=solution_dim,
            dims=dims,
            ranges=ranges,
            learning_rate=search.learning_rate,
            threshold_min=search.threshold_min,
            qd_score_offset=search.threshold_min,
            seed=config.seed,
            solution_dtype=np.float32,
        )
        self.result_archive = GridArchive(
            solution_dim=solution_dim,
            dims=dims,
            ranges=ranges,
            qd_score_offset=search.threshold_min,
            seed=config.seed,
            solution_dtype=np.float32,
            extra_fields={"evaluation_id": ((), np.int64)},
        )
        emitters = [
            EvolutionStrategyEmitter(
                self.archive,
                x0=np.zeros(solution_dim),
                sigma0=search.sigma0,
                ranker="imp",
                selection_rule="mu",
                restart_rule="basic",
                es=search.es,
                batch_size=search.batch_size,
                seed=config.seed * 1000 + index,
            )
            for index in range(search.emitters)
        ]
        self.scheduler = Scheduler(self.archive, emitters)
        self.iteration = 0

    def ask(self) -> np.ndarray:
        """Parameter vectors for the next batch, shape (emitters * batch, dim)."""
        return self.scheduler.ask()

    def tell(self, solutions: np.ndarray, objectives: np.ndarray, measures: np.ndarray,
             succeeded: np.ndarray, evaluation_ids: np.ndarray) -> None:
        """Report a batch's results; failed entries may hold NaN objective and measures."""
        succeeded = np.asarray(succeeded, dtype=bool)
        objectives = np.where(succeeded, objectives, self._threshold_min - 1.0)
        fallback = np.broadcast_to(self._ranges[:, 0], measures.shape)
        measures = np.where(succeeded[:, None], measures, fallback)
        measures = np.clip(measures, self._ranges[:, 0], self._ranges[:, 1])
        self.scheduler.tell(objectives, measures)
        if succeeded.any():
            self.result_archive.add(
                solutions[succeeded],
                objectives[succeeded],
                measures[succeeded],
                evaluation_id=np.asarray(evaluation_ids)[succeeded],
            )
        self.iteration += 1

    def stats(self) -> ArchiveStats:
        """Coverage, QD score and best objective of the result archive."""
        stats = self.result_archive.stats
        best = None if stats.obj_max is None else float(stats.obj_max)
        return ArchiveStats(
            cells=int(self.result_archive.cells),
            filled=int(stats.num_elites),
            coverage=float(stats.coverage),
            qd_score=float(stats.qd_score),
            best_objective=best,
        )

    def elites(self) -> dict[str, np.ndarray]:
        """The result archive's elites: index, objective, measures, evaluation_id."""
        return self.result_archive.data(["index", "objective", "measures", "evaluation_id"])

    def save(self, path: Path) -> None:
        """Pickle the whole search atomically (temp file, fsync, rename)."""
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
        return payload["search"]
