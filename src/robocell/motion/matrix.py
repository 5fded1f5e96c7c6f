"""Motion-time matrices: the costs of a robot's sequencing graph between all its configurations.

Lazy (thesis section 2.5): `lower` holds, for every ordered pair, the per-axis time-optimal PTP
bound (vectorized; a lower bound on ANY motion between the two configurations). Planned and
certified durations are computed only on demand (`time(i, j)`, `plan(pairs)`) and cached;
`matrix()` mixes both (planned where known, the bound elsewhere). Durations are symmetric
(a certified path reversed is certified; both timings are time-reversal symmetric), so planning
(i, j) also fills (j, i). Pairs with no motion get +inf and their error message in `failures`.
Large batches can be spread over worker processes (`plan(pairs, processes=k)`); each worker
rebuilds the world from its pickle and has its own data.
"""
from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor

import numpy as np

from robocell.errors import NoPathError
from robocell.motion.motion import Motion, ptp_motion
from robocell.motion.planner import plan_motion
from robocell.motion.timing import ptp_lower_bound, toppra_timing


def reverse_motion(model, m: Motion) -> Motion:
    """The same certified path backwards, retimed the same way."""
    W = m.waypoints[::-1].copy()
    if m.timing == "toppra":
        traj, duration, _, ss = toppra_timing(W, model.qd_max, model.qdd_max)
        times = np.interp(ss, traj._ss, traj._ts)
        times[-1] = duration
        chords = None if m.chords is None else m.chords[::-1].copy()
        return Motion(m.robot, W, times, duration, "toppra", m.method, m.certified, 0, (), traj,
                      chords, m.chord_margin)
    return ptp_motion(m.robot, model, W, method=m.method, certified=m.certified)


_WORKER = {}


def _worker_init(world, robot, kw):
    _WORKER.update(world=world, robot=robot, kw=kw, data=world.create_data())


def _worker_plan(args):
    i, j, q0, q1 = args
    w = _WORKER
    try:
        return i, j, plan_motion(w["world"], w["robot"], q0, q1, data=w["data"], **w["kw"]), None
    except NoPathError as e:
        return i, j, None, str(e)


class MotionTimeMatrix:
    """Lazy motion-time matrix of one robot over configurations (n, 6)."""

    def __init__(self, world, robot: str, configs, **plan_kw):
        self.world = world
        self.robot = robot
        self.model = world.models[robot]
        self.configs = np.atleast_2d(np.asarray(configs, float))
        self.plan_kw = plan_kw
        self.lower = ptp_lower_bound(self.model.qd_max, self.model.qdd_max, self.configs, self.configs)
        n = len(self.configs)
        self._planned = np.full((n, n), np.nan)
        np.fill_diagonal(self._planned, 0.0)
        self._motions: dict = {}
        self.failures: dict = {}
        self._data = world.create_data()

    @property
    def num_configs(self) -> int:
        return len(self.configs)

    def is_planned(self, i: int, j: int) -> bool:
        return not np.isnan(self._planned[i, j])

    @property
    def num_planned(self) -> int:
        return int((~np.isnan(self._planned)).sum() - self.num_configs)

    def _store(self, i, j, m, err):
        if m is None:
            self._planned[i, j] = self._planned[j, i] = np.inf
            self.failures[(i, j)] = self.failures[(j, i)] = err
        else:
            self._planned[i, j] = self._planned[j, i] = m.duration
            self._motions[(i, j)] = m

    def motion(self, i: int, j: int) -> Motion:
        """Certified motion configs[i] -> configs[j] (planned on first use). NoPathError if none."""
        if (i, j) in self._motions:
            return self._motions[(i, j)]
        if (j, i) in self._motions:
            m = reverse_motion(self.model, self._motions[(j, i)])
            self._motions[(i, j)] = m
            return m
        if (i, j) in self.failures:
            raise NoPathError(self.failures[(i, j)])
        try:
            m = plan_motion(self.world, self.robot, self.configs[i], self.configs[j], data=self._data,
                            **self.plan_kw)
        except NoPathError as e:
            self._store(i, j, None, str(e))
            raise
        self._store(i, j, m, None)
        return m

    def time(self, i: int, j: int) -> float:
        """Planned, certified duration (s) of configs[i] -> configs[j]; +inf if no motion exists."""
        if i == j:
            return 0.0
        if not self.is_planned(i, j):
            try:
                self.motion(i, j)
            except NoPathError:
                pass
        return float(self._planned[i, j])

    def plan(self, pairs, processes: int = 1) -> None:
        """Plan every (i, j) in pairs not yet known; processes > 1 uses a process pool."""
        todo, seen = [], set()
        for i, j in pairs:
            key = (min(i, j), max(i, j))
            if i != j and not self.is_planned(i, j) and key not in seen:
                seen.add(key)
                todo.append((int(i), int(j)))
        if processes <= 1 or len(todo) < 2 * processes:
            for i, j in todo:
                self.time(i, j)
            return
        jobs = [(i, j, self.configs[i], self.configs[j]) for i, j in todo]
        with ProcessPoolExecutor(processes, initializer=_worker_init,
                                 initargs=(self.world, self.robot, self.plan_kw)) as ex:
            for i, j, m, err in ex.map(_worker_plan, jobs, chunksize=max(1, len(jobs) // (4 * processes))):
                self._store(i, j, m, err)

    def matrix(self) -> np.ndarray:
        """(n, n) s: planned durations where known, the lower bound elsewhere."""
        return np.where(np.isnan(self._planned), self.lower, self._planned)
