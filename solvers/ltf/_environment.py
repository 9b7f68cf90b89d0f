"""One classical-MAPF episode of Follower: observe, plan, act for all agents at once, resolve collisions.

Classical MAPF variant of the paper: an agent stops for good when it first reaches its
goal (it stays there as a waiting agent that others see and cannot enter), and the run
ends when every agent is at its goal or at the makespan limit.
"""

import time
from dataclasses import dataclass

import numpy as np
import torch

from ltf._collisions import SoftCollisionRule
from ltf._guide import GuidePlanner, StaticField
from ltf._network import ActionSampler, FollowerNetwork
from ltf._observation import ObservationBuilder


@dataclass(frozen=True)
class EpisodeResult:
    """How an episode ended and what the agents did.

    Attributes
    ----------
    status : str
        "solved" (all agents at goal), "makespan_limit" or "timeout" (CPU deadline).
    trajectory : np.ndarray
        (T + 1, N, 2) int (row, col) of every agent at timesteps 0..T.
    arrival_times : np.ndarray
        (N,) the timestep each agent reached (and from then on stayed at) its goal, -1
        for agents that did not.
    planned_paths : int
        Guide paths computed (one per agent still moving per step).
    """

    status: str
    trajectory: np.ndarray
    arrival_times: np.ndarray
    planned_paths: int

    @property
    def steps(self) -> int:
        """Timesteps simulated."""
        return len(self.trajectory) - 1

    @property
    def agents_at_goal(self) -> int:
        """Agents at their goal at the last timestep."""
        return int((self.arrival_times >= 0).sum())

    @property
    def success_rate(self) -> float:
        """Fraction of agents at their goal at the last timestep (the paper's SR)."""
        return self.agents_at_goal / max(len(self.arrival_times), 1)

    @property
    def soc(self) -> int | None:
        """Sum of arrival times when all agents arrived, else None."""
        return int(self.arrival_times.sum()) if self.status == "solved" else None

    @property
    def makespan(self) -> int | None:
        """Largest arrival time when all agents arrived, else None."""
        if self.status != "solved":
            return None
        return int(self.arrival_times.max()) if len(self.arrival_times) else 0

    def paths(self) -> list[list[tuple[int, int]]]:
        """Per agent its (row, col) cells from timestep 0 to its arrival (or the end)."""
        result = []
        for agent in range(self.trajectory.shape[1]):
            end = self.arrival_times[agent] if self.arrival_times[agent] >= 0 else self.steps
            cells = self.trajectory[: end + 1, agent]
            result.append([(int(row), int(col)) for row, col in cells])
        return result


class FollowerSolver:
    """Runs Follower episodes with one network.

    Parameters
    ----------
    network : FollowerNetwork
        The loaded actor; its config gives the window radii and planner switches.
    """

    def __init__(self, network: FollowerNetwork) -> None:
        self.network = network.eval()
        self.config = network.config
        self._field: StaticField | None = None  # the last map's, reused by its next instances

    def warm_up(self) -> None:
        """One tiny episode: loads the compiled kernels and the network's first-call state.

        Start-up work, so that it is not counted in (or hidden behind) the first real
        instance.
        """
        self.solve(np.zeros((2, 2), dtype=bool), np.array([(0, 0)]), np.array([(1, 1)]), makespan_limit=2, seed=0)

    def solve(
        self,
        obstacles: np.ndarray,
        starts: np.ndarray,
        goals: np.ndarray,
        makespan_limit: int,
        seed: int,
        cpu_deadline: float | None = None,
    ) -> EpisodeResult:
        """Run one episode.

        Parameters
        ----------
        obstacles : np.ndarray
            Boolean (height, width) map.
        starts, goals : np.ndarray
            (N, 2) int (row, col) per agent, on free cells, starts pairwise distinct.
        makespan_limit : int
            The episode stops after this many steps.
        seed : int
            Seed of the action sampling.
        cpu_deadline : float, optional
            Stop with "timeout" once ``time.process_time()`` passes this value.
        """
        config = self.config
        starts = np.asarray(starts, dtype=np.int64).reshape(-1, 2)
        goals = np.asarray(goals, dtype=np.int64).reshape(-1, 2)
        num_agents = len(starts)
        planner = GuidePlanner(
            obstacles, goals, config.obs_radius, config.use_static_cost, config.use_dynamic_cost, self._field
        )
        self._field = planner.field
        observations = ObservationBuilder(obstacles, config.obs_radius, config.network_input_radius)
        collisions = SoftCollisionRule(obstacles)
        sampler = ActionSampler(seed)
        hidden = self.network.initial_hidden(num_agents)

        positions = starts.copy()
        at_goal = (positions == goals).all(axis=1)
        arrival = np.where(at_goal, 0, -1)
        trajectory = [positions.copy()]
        planned = 0
        timed_out = False
        for step in range(makespan_limit):
            if at_goal.all():
                break
            if cpu_deadline is not None and time.process_time() > cpu_deadline:
                timed_out = True
                break
            moving = np.flatnonzero(~at_goal)
            planner.observe(positions, moving)
            paths = planner.plan(positions, moving)
            planned += len(moving)
            batch = torch.from_numpy(observations.build(positions, moving, paths))
            with torch.inference_mode():
                logits, new_hidden = self.network(batch, hidden[moving])
                hidden[moving] = new_hidden
            actions = np.zeros(num_agents, dtype=np.int64)
            actions[moving] = sampler.sample(logits).numpy()
            positions = collisions.step(positions, actions)
            arrived = ~at_goal & (positions == goals).all(axis=1)
            arrival[arrived] = step + 1
            at_goal |= arrived
            trajectory.append(positions.copy())
        if at_goal.all():
            status = "solved"
        else:
            status = "timeout" if timed_out else "makespan_limit"
        return EpisodeResult(status, np.stack(trajectory), arrival, planned)
