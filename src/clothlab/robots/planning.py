"""Joint-space motion planning: OMPL's RRT-Connect with collision checks through MuJoCo.

A state is valid if it lies within the joint limits and the scene reports no contact: robot
self-collision, the other arm, the table and the obstacle spheres (the cloth's particles,
:meth:`RobotScene.set_obstacles`). OMPL checks motions at ``resolution`` of the space's
extent; the returned path is re-checked densely (every ``check_step`` radians of the largest
joint motion) so that a plan never passes through an obstacle between two checked states.
Paths are simplified (OMPL's shortcutting and smoothing) and then time-parametrized under the
arms' joint speed and acceleration limits (:mod:`clothlab.robots.trajectory`).

Failures are :class:`PlanResult` values with a reason, never exceptions in an episode.
Determinism: OMPL's random generator is seeded once per process (:data:`OMPL_SEED`), so a
process that runs the same sequence of plans gets the same paths.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from clothlab.robots.scene import RobotScene
from clothlab.robots.trajectory import Trajectory, time_parametrize

OMPL_SEED = 7
_SEEDED = False


def _ompl():
    """OMPL's modules, quiet and seeded on first use."""
    global _SEEDED
    from ompl import base, geometric, util

    if not _SEEDED:
        util.setLogLevel(util.LogLevel.LOG_NONE)
        util.RNG.setSeed(OMPL_SEED)
        _SEEDED = True
    return base, geometric


@dataclass(frozen=True)
class PlanConfig:
    """Settings of :class:`MotionPlanner`.

    Attributes:
        time_limit: Planning time budget [s].
        resolution: OMPL's motion-checking step [rad] (OMPL takes it as a fraction of the
            space's extent; it is converted).
        check_step: Dense re-check step of the final path [rad]; a path that fails the
            re-check is planned again within the time budget.
        simplify: Shortcut and smooth the path (OMPL's path simplifier).
        simplify_time: Time budget of the simplification [s].
        step: RRT-Connect's extension length [rad] (OMPL's "range"; 0: OMPL's default).
        max_checks: Stop RRT-Connect after this many state validity checks (0: only the
            time limit). With a budget, and OMPL's generator reseeded before the plan
            (:meth:`MotionPlanner.plan`'s ``seed``), whether and how a plan succeeds does not
            depend on the machine's speed (the time limit stays as a safety net).
    """

    time_limit: float = 2.0
    resolution: float = 0.02
    check_step: float = 0.01
    simplify: bool = True
    simplify_time: float = 0.2
    step: float = 0.0
    max_checks: int = 0

    def __post_init__(self) -> None:
        if int(self.max_checks) != self.max_checks or self.max_checks < 0:
            raise ValueError(f"max_checks must be an integer >= 0, got {self.max_checks}")
        if not (np.isfinite(self.step) and self.step >= 0):
            raise ValueError(f"step must be >= 0 [rad], got {self.step}")
        for name in ("time_limit", "resolution", "check_step", "simplify_time"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be positive, got {value}")


@dataclass(frozen=True)
class PlanResult:
    """Outcome of a plan.

    Attributes:
        success: Whether a collision-free path was found.
        path: Waypoints of the planned joints [rad], shape (K, J) (empty on failure).
        trajectory: The path timed under the speed/acceleration limits (``None`` on failure).
        reason: Why planning failed ('' on success).
        planning_time: Wall time spent [s].
    """

    success: bool
    path: np.ndarray
    trajectory: Trajectory | None
    reason: str
    planning_time: float


class MotionPlanner:
    """RRT-Connect for the joints of some arms of a scene (others stay where they are).

    Args:
        scene: The robot scene; its configuration is changed while planning and restored.
        arms: Arms to plan for (default all).
        config: Planner settings.
    """

    def __init__(
        self, scene: RobotScene, arms: Sequence[str] | None = None, config: PlanConfig | None = None
    ) -> None:
        self.scene = scene
        self.arms = tuple(arms) if arms is not None else tuple(scene.arms)
        self.config = config or PlanConfig()
        self.joints, self.lower, self.upper = scene.group(self.arms)
        self.max_speed = np.concatenate(
            [np.full(len(scene.arm(a).qpos), scene.arm(a).spec.max_speed) for a in self.arms]
        )
        self.max_acceleration = np.concatenate(
            [np.full(len(scene.arm(a).qpos), scene.arm(a).spec.max_acceleration) for a in self.arms]
        )
        self._base = scene.configuration
        self.checks = 0

    def hold(self, q: np.ndarray) -> None:
        """Sets where the joints this planner does not move are, from a full configuration,
        shape (nq,) (a full ``start`` passed to :meth:`plan` does the same)."""
        q = np.asarray(q, dtype=float)
        if q.shape != (self.scene.model.nq,) or not np.all(np.isfinite(q)):
            raise ValueError(f"q must be finite with shape ({self.scene.model.nq},)")
        self._base = q.copy()

    # ------------------------------------------------------------------ validity
    def _collision_free(self, q: np.ndarray) -> bool:
        self.checks += 1
        full = self._base.copy()
        full[self.joints] = q
        return not self.scene.in_collision(full)

    def is_valid(self, q: np.ndarray) -> bool:
        """Within limits and collision-free (joints of this planner, shape (J,))."""
        q = np.asarray(q, dtype=float)
        return bool(np.all(q >= self.lower) and np.all(q <= self.upper)) and self._collision_free(q)

    def first_collision(self, path: np.ndarray, step: float | None = None) -> int | None:
        """Index of the first densely interpolated state of ``path`` (shape (K, J)) that is
        invalid, or ``None`` if the whole path is valid."""
        step = self.config.check_step if step is None else step
        index = 0
        for a, b in zip(path[:-1], path[1:], strict=True):
            count = max(1, int(np.ceil(np.max(np.abs(b - a)) / step)))
            for k in range(count):
                if not self.is_valid(a + (b - a) * (k / count)):
                    return index
                index += 1
        return None if self.is_valid(path[-1]) else index

    def _explain(self, q: np.ndarray, what: str) -> str:
        if np.any(q < self.lower - 1e-9) or np.any(q > self.upper + 1e-9):
            bad = np.nonzero((q < self.lower - 1e-9) | (q > self.upper + 1e-9))[0]
            return f"{what} configuration outside the joint limits (joints {bad.tolist()})"
        full = self._base.copy()
        full[self.joints] = q
        self.scene.set_configuration(full)
        pairs = sorted({(a, b) for a, b, d in self.scene.contacts() if d < 0})
        return f"{what} configuration in collision: {pairs[:3]}"

    # ------------------------------------------------------------------ planning
    def plan(self, start: np.ndarray, goal: np.ndarray, seed: int | None = None) -> PlanResult:
        """A collision-free path from ``start`` to ``goal``.

        Args:
            start: Joint positions of the planned joints [rad], shape (J,), or a full
                configuration, shape (nq,) (which also sets the joints not planned).
            goal: Goal joint positions, shape (J,) or (nq,).
            seed: Reseeds OMPL's random generator first, so that the plan does not depend on
                the plans before it (default: continue the process's sequence).
        """
        began = time.perf_counter()
        if seed is not None:
            from ompl import util

            _ompl()
            util.RNG.setSeed(int(seed) % (2**31 - 1) + 1)
        saved = self.scene.configuration
        try:
            start, goal = self._group(start, "start"), self._group(goal, "goal")
            for q, what in ((start, "start"), (goal, "goal")):
                if not self.is_valid(q):
                    return self._failure(self._explain(q, what), began)
            reason = f"RRT-Connect found no path within {self.config.time_limit} s"
            path = None
            while time.perf_counter() - began < self.config.time_limit:
                remaining = self.config.time_limit - (time.perf_counter() - began)
                path = self._rrt_connect(start, goal, remaining)
                if path is None:
                    break
                bad = self.first_collision(path)
                if bad is None:
                    break
                reason = f"every path found collides under the dense re-check (step {bad})"
                path = None
            if path is None:
                return self._failure(reason, began)
            trajectory = time_parametrize(path, self.max_speed, self.max_acceleration)
            return PlanResult(True, path, trajectory, "", time.perf_counter() - began)
        finally:
            self.scene.set_configuration(saved)

    def _group(self, q: np.ndarray, what: str) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if q.shape == (self.scene.model.nq,):
            if what == "start":
                self._base = q.copy()
            q = q[self.joints]
        if q.shape != (len(self.joints),):
            raise ValueError(
                f"{what} must have shape ({len(self.joints)},) or ({self.scene.model.nq},), "
                f"got {q.shape}"
            )
        if not np.all(np.isfinite(q)):
            raise ValueError(f"{what} contains NaN or infinite values")
        return q

    def _failure(self, reason: str, began: float) -> PlanResult:
        empty = np.zeros((0, len(self.joints)))
        return PlanResult(False, empty, None, reason, time.perf_counter() - began)

    def _rrt_connect(
        self, start: np.ndarray, goal: np.ndarray, time_limit: float
    ) -> np.ndarray | None:
        base, geometric = _ompl()
        dimension = len(self.joints)
        space = base.RealVectorStateSpace(dimension)
        bounds = base.RealVectorBounds(dimension)
        for k in range(dimension):
            bounds.setLow(k, float(self.lower[k]))
            bounds.setHigh(k, float(self.upper[k]))
        space.setBounds(bounds)
        setup = geometric.SimpleSetup(space)
        setup.setStateValidityChecker(
            lambda state: self._collision_free(np.array(state[0:dimension]))
        )
        setup.getSpaceInformation().setStateValidityCheckingResolution(
            min(1.0, self.config.resolution / space.getMaximumExtent())
        )
        states = []
        for values in (start, goal):
            state = space.allocState()
            for k in range(dimension):
                state[k] = float(values[k])
            states.append(state)
        setup.setStartAndGoalStates(states[0], states[1])
        planner = geometric.RRTConnect(setup.getSpaceInformation())
        if self.config.step > 0:
            planner.setRange(self.config.step)
        setup.setPlanner(planner)
        if self.config.max_checks > 0:
            budget = _CheckBudget(self, self.config.max_checks, time_limit)
            condition = base.PlannerTerminationCondition(budget)
            status = setup.solve(condition)
            del condition  # the callable's reference cycle, or nanobind reports a leak at exit
        else:
            status = setup.solve(time_limit)
        if not (status and setup.haveExactSolutionPath()):
            return None
        if self.config.simplify:
            setup.simplifySolution(self.config.simplify_time)
        solution = setup.getSolutionPath()
        return np.array(
            [solution.getState(i)[0:dimension] for i in range(solution.getStateCount())]
        )


class _CheckBudget:
    """OMPL termination: a validity-check budget, with the time limit as a safety net."""

    def __init__(self, planner: MotionPlanner, checks: int, time_limit: float) -> None:
        self.planner, self.last = planner, planner.checks + checks
        self.deadline = time.perf_counter() + time_limit

    def __call__(self) -> bool:
        return self.planner.checks > self.last or time.perf_counter() > self.deadline
