"""R||Cmax with alternatives and conflicts: assign every task to one robot (and one alternative).

Model (thesis eq. 2.2 and the partitioning model 3.3)::

    min c   s.t.  sum_{i, a} t[i, r, a] x[i, r, a] <= c      for every robot r     (load)
                  sum_{r, a} x[i, r, a] = 1                   for every task i      (assignment)
                  x[o1] + x[o2] <= 1                          for every conflict pair (o1, o2)

An *option* is a triple (task, robot, alternative). Times are in seconds (or any one unit);
``inf`` means the robot may not do the task. Without ``alternatives`` every allowed (task, robot)
has one option with alternative index 0 and time ``times[task, robot]``.

Solution layout: ``{"machines": [robot index per task], "alternatives": [alternative per task],
"loads": [load per robot]}``.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from robocell.errors import StationError
from robocell.files import read_input
from robocell.balancing.params import LagrangianParams
from robocell.params import pick
from robocell.result import Limit, SolveResult, Status, resolve_method

Option = tuple[int, int, int]  # (task, robot, alternative)
MAX_OPTIONS = 10_000_000       # (task, machine) times a file may give: bounds memory and work


@dataclass(frozen=True)
class RcmaxProblem:
    """Unrelated parallel machines with alternatives and conflict pairs (immutable).

    times:        (num_tasks, num_robots) float, ``inf`` = robot not allowed for the task. With
                  ``alternatives`` given it is recomputed as the minimum over the alternatives.
    alternatives: optional ``alternatives[task][robot] = [time of each alternative]`` (empty list =
                  not allowed).
    conflicts:    pairs of options ``((task, robot, alt), (task, robot, alt))`` that may not both be
                  selected (robot configurations too close to each other).
    """

    times: np.ndarray
    alternatives: tuple | None = None
    conflicts: tuple = ()
    name: str = "rcmax"
    # derived, flat option arrays (filled in __post_init__)
    opt_task: np.ndarray = field(init=False, repr=False)
    opt_robot: np.ndarray = field(init=False, repr=False)
    opt_alt: np.ndarray = field(init=False, repr=False)
    opt_time: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        times = np.array(self.times, dtype=float)
        if times.ndim != 2 or times.shape[0] < 1 or times.shape[1] < 1:
            raise StationError("times must be a (tasks, robots) matrix", key="times",
                               value=getattr(times, "shape", None), fix="pass a 2-D array")
        n, m = times.shape
        tasks, robots, alts, vals = [], [], [], []
        if self.alternatives is not None:
            alt = tuple(tuple(tuple(float(t) for t in self.alternatives[i][r]) for r in range(m))
                        for i in range(n)) if len(self.alternatives) == n else None
            if alt is None:
                raise StationError("alternatives must have one entry per task", key="alternatives",
                                   value=len(self.alternatives), fix=f"give {n} task entries")
            object.__setattr__(self, "alternatives", alt)
            times = np.full((n, m), np.inf)
            for i in range(n):
                for r in range(m):
                    for a, t in enumerate(alt[i][r]):
                        tasks.append(i); robots.append(r); alts.append(a); vals.append(t)
                    if alt[i][r]:
                        times[i, r] = min(alt[i][r])
        else:
            ii, rr = np.nonzero(np.isfinite(times))
            tasks, robots, alts, vals = ii.tolist(), rr.tolist(), [0] * len(ii), times[ii, rr].tolist()
        vals_a = np.array(vals, dtype=float)
        if np.any(np.isnan(times)) or np.any(vals_a < 0):
            raise StationError("times must be >= 0 (inf = not allowed)", key="times",
                               value=float(np.nanmin(times)) if not np.all(np.isnan(times)) else "nan",
                               fix="use non-negative times")
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "opt_task", np.array(tasks, dtype=np.int64))
        object.__setattr__(self, "opt_robot", np.array(robots, dtype=np.int64))
        object.__setattr__(self, "opt_alt", np.array(alts, dtype=np.int64))
        object.__setattr__(self, "opt_time", vals_a)
        conf = []
        for k, pair in enumerate(self.conflicts):
            try:
                (a, b) = pair
                a = tuple(int(x) for x in a); b = tuple(int(x) for x in b)
                assert len(a) == 3 and len(b) == 3
            except Exception:
                raise StationError("a conflict is a pair of (task, robot, alternative) triples",
                                   key=f"conflicts[{k}]", value=pair, fix="e.g. [[0, 1, 0], [3, 2, 0]]")
            for o in (a, b):
                if self.option_time(o) is None:
                    raise StationError("conflict names an option that does not exist",
                                       key=f"conflicts[{k}]", value=list(o),
                                       fix="use (task, robot, alternative) of an allowed option")
            conf.append((a, b))
        object.__setattr__(self, "conflicts", tuple(conf))

    @property
    def num_tasks(self) -> int:
        return self.times.shape[0]

    @property
    def num_robots(self) -> int:
        return self.times.shape[1]

    @property
    def is_integral(self) -> bool:
        t = self.opt_time
        return bool(np.all(t == np.round(t)))

    def option_time(self, option: Option) -> float | None:
        """Time of option (task, robot, alt); None when it does not exist."""
        i, r, a = option
        if not (0 <= i < self.num_tasks and 0 <= r < self.num_robots):
            return None
        if self.alternatives is None:
            return float(self.times[i, r]) if a == 0 and math.isfinite(self.times[i, r]) else None
        alts = self.alternatives[i][r]
        return float(alts[a]) if 0 <= a < len(alts) else None


# ----------------------------------------------------------------------------------- reading
def read_fanjul_ruiz(path: str | Path) -> RcmaxProblem:
    """Read a Fanjul-Peyro & Ruiz instance: ``n m 1`` / ``m`` / per job pairs ``machine p``."""
    path = Path(path)
    text = read_input(path, errors="replace")
    numbered = [(k + 1, ln.split()) for k, ln in enumerate(text.splitlines()) if ln.strip()]
    lines = [tok for _, tok in numbered]
    try:
        n, m = int(lines[0][0]), int(lines[0][1])
    except (IndexError, ValueError):
        raise StationError("first line must be 'n m 1'", file=str(path), key="line 1",
                           value=" ".join(lines[0])[:60] if lines else "", fix="use the Fanjul-Ruiz format")
    if n < 1 or m < 1:
        raise StationError("need at least one job and one machine", file=str(path), key="line 1",
                           value=f"{n} {m}", fix="the first line is 'jobs machines 1'")
    if n * m > MAX_OPTIONS:
        raise StationError(f"{n} jobs x {m} machines is beyond the limit of {MAX_OPTIONS} "
                           "(job, machine) times", file=str(path), key="line 1", value=f"{n} {m}",
                           fix="split the instance")
    if len(lines) < n + 2:
        raise StationError(f"expected {n} job lines after the header", file=str(path),
                           key=f"line {len(lines) + 1}", value=len(lines) - 2,
                           fix="the file is truncated")
    times = np.full((n, m), np.inf)
    for j in range(n):
        lno, tok = numbered[2 + j]
        try:
            vals = [int(x) for x in tok]
        except ValueError:
            raise StationError("job line must hold integer pairs 'machine time'", file=str(path),
                               key=f"line {lno}", value=" ".join(tok)[:60], fix="fix the line")
        if len(vals) != 2 * m:
            raise StationError(f"job line must hold {m} pairs 'machine time'", file=str(path),
                               key=f"line {lno}", value=len(vals) // 2, fix="fix the line")
        for k in range(m):
            mi, p = vals[2 * k], vals[2 * k + 1]
            if not 0 <= mi < m:
                raise StationError("machine index out of range", file=str(path), key=f"line {lno}",
                                   value=mi, fix=f"use 0..{m - 1}")
            if p < 0:
                raise StationError(f"negative time for machine {mi}", file=str(path),
                                   key=f"line {lno}", value=p, fix="times must be >= 0")
            times[j, mi] = p
    return RcmaxProblem(times, name=path.stem)


def _check_times(path, times, alternatives=None) -> None:
    """Finite times >= 0 (null = not allowed) and every task allowed on some machine: input
    errors naming the entry (exit 2). An instance that is infeasible only through its conflicts
    is a result (status infeasible, exit 1)."""
    for i, row in enumerate(times):
        for r, t in enumerate(row):
            if np.isnan(t):
                raise StationError("time is NaN", file=str(path), key=f"times[{i}][{r}]",
                                   value="NaN", fix="give seconds >= 0, or null = not allowed")
            if t < 0:
                raise StationError("negative time", file=str(path), key=f"times[{i}][{r}]",
                                   value=float(t), fix="times must be >= 0")
    if alternatives is None:
        for i, row in enumerate(times):
            if not np.isfinite(row).any():
                raise StationError("task has no allowed machine (every time is null)", file=str(path),
                                   key=f"times[{i}]", fix="give the task a time on some machine")



def read_rcmax(path: str | Path) -> RcmaxProblem:
    """Read an R||Cmax file: Fanjul-Ruiz text format, or JSON ``{"times": [[...]], "alternatives":
    ..., "conflicts": ...}`` (``null`` in times = not allowed)."""
    path = Path(path)
    if path.suffix.lower() != ".json":
        return read_fanjul_ruiz(path)
    import json
    try:
        data = json.loads(read_input(path))
    except json.JSONDecodeError as exc:
        raise StationError(f"invalid JSON at line {exc.lineno}", file=str(path), fix=exc.msg) from None
    if not isinstance(data, dict) or "times" not in data:
        raise StationError("missing key", file=str(path), key="times",
                           fix='give "times": [[t per robot] per task] (null = not allowed)')
    rows = data["times"]
    if not isinstance(rows, list) or not rows or not all(isinstance(r, list) for r in rows) \
            or len({len(r) for r in rows}) != 1 or not rows[0]:
        raise StationError("times must be a non-empty list of equally long rows", file=str(path),
                           key="times", fix="e.g. [[1.0, null], [2.0, 3.0]]")
    if len(rows) * len(rows[0]) > MAX_OPTIONS:
        raise StationError(f"beyond the limit of {MAX_OPTIONS} (task, machine) times", file=str(path),
                           key="times", value=f"{len(rows)} x {len(rows[0])}", fix="split the instance")
    for i, row in enumerate(rows):
        for r, t in enumerate(row):
            if t is not None and (isinstance(t, bool) or not isinstance(t, (int, float))):
                raise StationError("time must be a number or null", file=str(path),
                                   key=f"times[{i}][{r}]", value=t, fix="seconds >= 0, null = not allowed")
            if isinstance(t, float) and np.isinf(t):
                raise StationError("time is infinite", file=str(path), key=f"times[{i}][{r}]",
                                   value=t, fix="write null for a machine that may not do the task")
    times = np.array([[np.inf if t is None else float(t) for t in row] for row in rows])
    alts = data.get("alternatives")
    _check_times(path, times, alts)
    conflicts = data.get("conflicts", ())
    if not isinstance(conflicts, list) and conflicts != ():
        raise StationError("conflicts must be a list of pairs", file=str(path), key="conflicts",
                           fix="e.g. [[[0, 1, 0], [3, 2, 0]]]")
    try:
        if alts is not None:
            n, m = times.shape
            if not isinstance(alts, list) or len(alts) != n or not all(
                    isinstance(a, list) and len(a) == m and all(isinstance(x, list) for x in a) for a in alts):
                raise StationError("alternatives must be [task][machine] lists of times",
                                   key="alternatives", fix=f"give {n} tasks x {m} lists (empty = not allowed)")
            for i, a in enumerate(alts):
                for r, lst in enumerate(a):
                    for k, t in enumerate(lst):
                        if isinstance(t, bool) or not isinstance(t, (int, float)) or not np.isfinite(t) or t < 0:
                            raise StationError("alternative time must be a finite number >= 0",
                                               key=f"alternatives[{i}][{r}][{k}]", value=t,
                                               fix="seconds >= 0")
                if not any(a):
                    raise StationError("task has no allowed machine (every alternative list is empty)",
                                       key=f"alternatives[{i}]", fix="give the task a time on some machine")
        return RcmaxProblem(times, alternatives=alts, conflicts=tuple(conflicts), name=path.stem)
    except StationError as exc:
        if exc.file:
            raise
        raise StationError(str(exc), file=str(path)) from None


# ----------------------------------------------------------------------------------- checking
def check_rcmax(problem: RcmaxProblem, solution: dict) -> list[str]:
    """Independent feasibility check; returns the list of violations (empty = valid).

    Uses only the problem's definition (times, alternatives, conflicts), not solver code.
    """
    out = []
    machines = solution.get("machines")
    alts = solution.get("alternatives") or [0] * problem.num_tasks
    if machines is None or len(machines) != problem.num_tasks:
        return [f"need one machine per task ({problem.num_tasks})"]
    chosen = set()
    for i, (r, a) in enumerate(zip(machines, alts)):
        if problem.option_time((i, int(r), int(a))) is None:
            out.append(f"task {i}: robot {r} alternative {a} not allowed")
        chosen.add((i, int(r), int(a)))
    for a, b in problem.conflicts:
        if a in chosen and b in chosen:
            out.append(f"conflict {list(a)} and {list(b)} both selected")
    return out


def rcmax_makespan(problem: RcmaxProblem, machines, alternatives=None) -> float:
    """Makespan recomputed from scratch (max over robots of the sum of chosen option times)."""
    loads = [0.0] * problem.num_robots
    alternatives = alternatives or [0] * problem.num_tasks
    for i, (r, a) in enumerate(zip(machines, alternatives)):
        loads[int(r)] += problem.option_time((i, int(r), int(a)))
    return max(loads)


# ----------------------------------------------------------------------------------- helpers
def _trivial_bound(problem: RcmaxProblem) -> float:
    mins = problem.times.min(axis=1)
    if not np.all(np.isfinite(mins)):
        return math.inf
    return float(max(mins.max(), mins.sum() / problem.num_robots))


def _lb_target(problem: RcmaxProblem, lb: float) -> float:
    """Makespan at which the local search may stop: the lower bound (rounded up for integer data)."""
    if not math.isfinite(lb):
        return -math.inf
    return float(math.ceil(lb - 1e-9)) if problem.is_integral else float(lb)


def _solution(problem: RcmaxProblem, machines, alts) -> dict:
    machines = [int(r) for r in machines]
    alts = [int(a) for a in alts]
    loads = [0.0] * problem.num_robots
    for i, (r, a) in enumerate(zip(machines, alts)):
        loads[r] += problem.option_time((i, r, a))
    return {"machines": machines, "alternatives": alts, "loads": loads}


def _result(problem, method, t0, machines, alts, bound, proven, limit, stats=None, infeasible=False):
    secs = time.perf_counter() - t0
    if infeasible:
        return SolveResult("rcmax", Status.INFEASIBLE, None, None, secs, {}, method, None, stats or {})
    if machines is None:
        return SolveResult("rcmax", Status.NO_SOLUTION, None, bound, secs, {}, method, limit, stats or {})
    sol = _solution(problem, machines, alts)
    obj = max(sol["loads"])
    tol = 1e-9 * max(1.0, abs(obj))
    if bound is not None and problem.is_integral:
        bound = math.ceil(bound - 1e-6)
    if bound is not None:
        bound = min(bound, obj)
    optimal = proven or (bound is not None and obj - bound <= tol)
    if optimal:
        bound = obj
    return SolveResult("rcmax", Status.OPTIMAL if optimal else Status.FEASIBLE, obj, bound, secs, sol,
                       method, None if optimal else limit, stats or {})


def _best_alt(problem: RcmaxProblem, i: int, r: int) -> int:
    if problem.alternatives is None:
        return 0
    a = problem.alternatives[i][r]
    return int(np.argmin(a))


# ----------------------------------------------------------------------------------- MILP (HiGHS)
def _quiet_highs(highspy):
    """A quiet Highs instance (robocell.highs.new_highs)."""
    from robocell.highs import new_highs
    return new_highs()


def solve_milp(problem: RcmaxProblem, *, time_limit: float = 30.0, seed: int = 0,
               upper_bound: float | None = None, hint=None, forbidden=None,
               max_solutions: int | None = None, lower_bound: float | None = None,
               work_costs=None, max_nodes: int | None = None) -> SolveResult:
    """MILP 3.3 on HiGHS (one thread). Bound = HiGHS' dual bound.

    upper_bound: only schedules with makespan <= upper_bound are searched (status INFEASIBLE with
    stats {"below": upper_bound} when there is none); forbidden: (tasks, robots) bool mask of pairs
    left out (reduced-cost fixing of the dedicated method); max_solutions: stop after that many
    improving solutions (status FEASIBLE unless HiGHS proved optimality); lower_bound: a proven lower
    bound on the makespan, given to HiGHS as the lower bound of the makespan variable (it stops
    when it reaches it); work_costs: optional cost per option (array like opt_time) minimized
    instead of the makespan, for feasibility runs with the makespan fixed (lower = upper bound):
    it steers HiGHS' LP and heuristics (e.g. total work, Lagrangian reduced costs); max_nodes:
    branch-and-bound node limit, a work limit that keeps the result independent of the machine's
    speed (then `limit` is Limit.NODES, not Limit.TIME)."""
    import highspy
    t0 = time.perf_counter()
    n, m = problem.num_tasks, problem.num_robots
    k = len(problem.opt_time)
    drop = None
    if forbidden is not None or upper_bound is not None:
        drop = np.zeros(k, dtype=bool)
        if forbidden is not None:
            drop |= forbidden[problem.opt_task, problem.opt_robot]
        if upper_bound is not None:
            drop |= problem.opt_time > upper_bound + 1e-9
        if not np.all(np.bincount(problem.opt_task[~drop], minlength=n) > 0):
            return SolveResult("rcmax", Status.INFEASIBLE, None, None, time.perf_counter() - t0, {},
                               "milp", None, {"below": upper_bound})
    if np.any(~np.isfinite(problem.times).any(axis=1)):
        return _result(problem, "milp", t0, None, None, None, True, None, infeasible=True)
    h = _quiet_highs(highspy)
    h.setOptionValue("threads", 1)
    h.setOptionValue("time_limit", float(max(time_limit, 0.01)))
    h.setOptionValue("random_seed", int(seed))
    h.setOptionValue("mip_rel_gap", 0.0)
    if max_nodes is not None:
        h.setOptionValue("mip_max_nodes", int(max_nodes))
    if problem.is_integral:
        h.setOptionValue("mip_abs_gap", 0.999)
    if max_solutions is not None:
        h.setOptionValue("mip_max_improving_sols", int(max_solutions))
    inf = highspy.kHighsInf
    # columns: options 0..k-1, then c
    ncol = k + 1
    col_cost = np.zeros(ncol); col_cost[k] = 1.0
    if work_costs is not None:
        col_cost[:k] = np.asarray(work_costs, dtype=float); col_cost[k] = 0.0
    lower = np.zeros(ncol); upper = np.ones(ncol); upper[k] = inf
    rows_lo, rows_hi, entries = [], [], []  # entries: (row, col, val)
    # load rows: sum t x - c <= 0
    for r in range(m):
        rows_lo.append(-inf); rows_hi.append(0.0)
    for o in range(k):
        entries.append((problem.opt_robot[o], o, problem.opt_time[o]))
    for r in range(m):
        entries.append((r, k, -1.0))
    # assignment rows
    for i in range(n):
        rows_lo.append(1.0); rows_hi.append(1.0)
    for o in range(k):
        entries.append((m + problem.opt_task[o], o, 1.0))
    index = {(int(problem.opt_task[o]), int(problem.opt_robot[o]), int(problem.opt_alt[o])): o
             for o in range(k)}
    for a, b in problem.conflicts:
        row = len(rows_lo)
        rows_lo.append(-inf); rows_hi.append(1.0)
        entries.append((row, index[a], 1.0)); entries.append((row, index[b], 1.0))
    ent = np.array(entries, dtype=float)
    order = np.lexsort((ent[:, 0], ent[:, 1]))
    ent = ent[order]
    cols = ent[:, 1].astype(np.int64)
    start = np.searchsorted(cols, np.arange(ncol + 1))
    lp = highspy.HighsLp()
    lp.num_col_ = ncol
    lp.num_row_ = len(rows_lo)
    lp.col_cost_ = col_cost
    lp.col_lower_ = lower
    lp.col_upper_ = upper
    lp.row_lower_ = np.array(rows_lo)
    lp.row_upper_ = np.array(rows_hi)
    lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
    lp.a_matrix_.start_ = start.astype(np.int32)
    lp.a_matrix_.index_ = ent[:, 0].astype(np.int32)
    lp.a_matrix_.value_ = ent[:, 2]
    lp.integrality_ = [highspy.HighsVarType.kInteger] * k + [highspy.HighsVarType.kContinuous]
    if drop is not None:
        upper[:k][drop] = 0.0
        lp.col_upper_ = upper
    h.passModel(lp)
    if upper_bound is not None or lower_bound is not None:
        h.changeColBounds(k, 0.0 if lower_bound is None else float(lower_bound),
                          inf if upper_bound is None else float(upper_bound))
    if hint is not None:
        x = np.zeros(ncol)
        mach, alts = hint
        for i, (r, a) in enumerate(zip(mach, alts)):
            x[index[(i, int(r), int(a))]] = 1.0
        x[k] = rcmax_makespan(problem, mach, alts)
        sol = highspy.HighsSolution()
        sol.col_value = list(x)
        h.setSolution(sol)
    h.run()
    status = h.getModelStatus()
    info = h.getInfo()
    if status == highspy.HighsModelStatus.kInfeasible:
        if drop is not None:
            return SolveResult("rcmax", Status.INFEASIBLE, None, None, time.perf_counter() - t0, {},
                               "milp", None, {"below": upper_bound})
        return _result(problem, "milp", t0, None, None, None, True, None, infeasible=True)
    bound = info.mip_dual_bound if math.isfinite(info.mip_dual_bound) else None
    if work_costs is not None:
        bound = lower_bound
    if info.primal_solution_status < 2:
        return _result(problem, "milp", t0, None, None, bound, False, "time")
    x = np.array(h.getSolution().col_value)[:k]
    chosen = np.nonzero(x > 0.5)[0]
    machines = [0] * n; alts = [0] * n
    for o in chosen:
        machines[problem.opt_task[o]] = int(problem.opt_robot[o]); alts[problem.opt_task[o]] = int(problem.opt_alt[o])
    proven = status == highspy.HighsModelStatus.kOptimal
    if work_costs is not None:   # HiGHS' bound and optimality are about the work, not the makespan
        bound, proven = lower_bound, False
    limit = Limit.TIME if status == highspy.HighsModelStatus.kTimeLimit else Limit.NODES
    return _result(problem, "milp", t0, machines, alts, bound, proven, limit,
                   {"nodes": int(info.mip_node_count)})


# ----------------------------------------------------------------------------------- CP-SAT
def _scale(problem: RcmaxProblem) -> float:
    return 1.0 if problem.is_integral else 1000.0


def solve_cpsat(problem: RcmaxProblem, *, time_limit: float = 30.0, seed: int = 0,
                upper_bound: float | None = None, lower_bound: float | None = None, hint=None,
                forbidden=None, workers: int = 1) -> SolveResult:
    """CP-SAT model of 3.3. Non-integer times are scaled by 1000 and rounded; the returned bound is
    then corrected by the rounding error (n * 0.5 / 1000), so it stays a proven bound.

    forbidden: optional (tasks, robots) bool mask of (task, robot) pairs proven not to be in any
    solution better than ``upper_bound`` (reduced-cost fixing, used by the dedicated method).
    """
    from ortools.sat.python import cp_model
    t0 = time.perf_counter()
    n, m = problem.num_tasks, problem.num_robots
    s = _scale(problem)
    it = np.round(problem.opt_time * s).astype(np.int64)
    model = cp_model.CpModel()
    cap = int(it.sum()) if upper_bound is None else int(math.floor(upper_bound * s + 1e-6))
    c = model.NewIntVar(0, max(cap, 0), "c")
    keep = [o for o in range(len(it)) if it[o] <= cap and
            (forbidden is None or not forbidden[problem.opt_task[o], problem.opt_robot[o]])]
    x = {o: model.NewBoolVar(f"x{o}") for o in keep}
    per_task = [[] for _ in range(n)]
    per_robot = [[] for _ in range(m)]
    for o in keep:
        per_task[problem.opt_task[o]].append(o)
        per_robot[problem.opt_robot[o]].append(o)
    for i in range(n):
        if not per_task[i]:
            return _result(problem, "cpsat", t0, None, None, None, True, None,
                           infeasible=upper_bound is None)
        model.AddExactlyOne([x[o] for o in per_task[i]])
    for r in range(m):
        if per_robot[r]:
            model.Add(sum(int(it[o]) * x[o] for o in per_robot[r]) <= c)
    index = {(int(problem.opt_task[o]), int(problem.opt_robot[o]), int(problem.opt_alt[o])): o for o in keep}
    for a, b in problem.conflicts:
        if a in index and b in index:
            model.AddBoolOr([x[index[a]].Not(), x[index[b]].Not()])
    if lower_bound is not None:
        model.Add(c >= int(math.ceil(lower_bound * s - 1e-6 - (0 if s == 1 else n * 0.5))))
    if hint is not None:
        mach, alts = hint
        sel = {index.get((i, int(r), int(a))) for i, (r, a) in enumerate(zip(mach, alts))}
        for o in keep:
            model.AddHint(x[o], o in sel)
    model.Minimize(c)
    solver = cp_model.CpSolver()
    solver.parameters.max_time_in_seconds = float(max(time_limit, 0.01))
    solver.parameters.num_workers = int(workers)
    solver.parameters.random_seed = int(seed)
    st = solver.Solve(model)
    err = 0.0 if s == 1 else n * 0.5 / s
    if st == cp_model.INFEASIBLE:
        if upper_bound is not None:  # nothing at or below upper_bound
            return SolveResult("rcmax", Status.INFEASIBLE, None, None, time.perf_counter() - t0, {},
                               "cpsat", None, {"below": upper_bound})
        return _result(problem, "cpsat", t0, None, None, None, True, None, infeasible=True)
    bound = solver.BestObjectiveBound() / s - err
    if st not in (cp_model.OPTIMAL, cp_model.FEASIBLE):
        return _result(problem, "cpsat", t0, None, None, bound, False, "time")
    machines = [0] * n; alts = [0] * n
    for o in keep:
        if solver.Value(x[o]):
            machines[problem.opt_task[o]] = int(problem.opt_robot[o]); alts[problem.opt_task[o]] = int(problem.opt_alt[o])
    proven = st == cp_model.OPTIMAL and s == 1
    return _result(problem, "cpsat", t0, machines, alts, bound, proven, "time",
                   {"branches": int(solver.NumBranches())})


# ----------------------------------------------------------------------------------- dedicated
# LagrangianParams (robocell.balancing.params): probe_share is the time of each call of the first
# (top-down) probe: a probe that has not proven the incumbent by then rarely does, and the cover
# phase decides such capacities faster; cover_share_lp is long because the LP branching's proofs
# need the time (the later steps rarely close).


def solve_lagrangian(problem: RcmaxProblem, *, time_limit: float = 30.0, seed: int = 0,
                     params: LagrangianParams = LagrangianParams()) -> SolveResult:
    """Dedicated exact method (after Åblad, Strömberg & Spensieri 2021, simplified):

    1. upper bound: greedy + iterated local search (moves, swaps and length-2 ejection chains off
       the critical robot, total-work-reducing moves/swaps between any robots; numba);
    2. lower bound: max(trivial bound, LP-free Lagrangian bound): for a trial makespan C the
       assignment constraints are relaxed with multipliers u >= 0 and each robot solves a 0-1
       knapsack (capacity C, weights t, profits u) by dynamic programming; if
       sum(u) - sum_r KP_r(u) > 0, no schedule has makespan <= C.  Subgradient ascent on u at
       C = UB - 1 (integer data; multipliers carried over between probes); the knapsack solutions
       are repaired into schedules (Lagrangian heuristic, no conflicts), which lower UB;
    2b. exact cover of near-optimal knapsack columns (rcmax_cover; integer data, no conflicts)
       at C = LB, LB + 1, ..., UB - 1 in turn: a cover is a schedule of makespan <= C, a
       complete pool without one proves C infeasible (LB = C + 1);
    3. the probe either proves the incumbent optimal or fixes (task, robot) pairs that cannot be
       in any better schedule (Lagrangian reduced costs), and HiGHS solves the reduced model
       restricted to makespan <= UB - 1 for the rest of the time (infeasible = the incumbent is
       optimal), stopping at each improving solution to retry the probe at the new incumbent.
    Conflicts and alternatives are relaxed in the bound (still a valid bound) and respected by the
    heuristic and the MILP. Non-integer data skip step 2 (MILP on the full model with the hint).
    ``params``: LagrangianParams (with the cover search's CoverParams inside).
    """
    from robocell.balancing import _rcmax_fast as fast
    from robocell.balancing.rcmax_cover import cover_search
    if not isinstance(params, LagrangianParams):
        raise TypeError("params must be a LagrangianParams")
    t0 = time.perf_counter()
    deadline = t0 + time_limit
    n, m = problem.num_tasks, problem.num_robots
    if np.any(~np.isfinite(problem.times).any(axis=1)):
        return _result(problem, "lagrangian", t0, None, None, None, True, None, infeasible=True)
    stats = {}
    lb = _trivial_bound(problem)
    has_conf = len(problem.conflicts) > 0
    best = None
    if not has_conf:
        P = np.where(np.isfinite(problem.times), problem.times, 1e18)
        # short first run (stops at the trivial bound); the probe below tells whether more is needed
        ls_time = (min(0.1 * time_limit, 0.05 + 0.0005 * n * m) if problem.is_integral
                   else min(0.15 * time_limit, 0.05 + 0.002 * n * m))   # no probe follows
        mach = fast.iterated_local_search(P, ls_time, int(seed), target=_lb_target(problem, lb))
        alts = [_best_alt(problem, i, int(r)) for i, r in enumerate(mach)]
        best = (list(map(int, mach)), alts)
        ub = rcmax_makespan(problem, *best)
        stats["heuristic"] = ub
        stats["heuristic_seconds"] = round(time.perf_counter() - t0, 3)
    else:
        r0 = solve_cpsat(problem, time_limit=min(2.0, 0.2 * time_limit), seed=seed)
        if r0.status == Status.INFEASIBLE:
            return _result(problem, "lagrangian", t0, None, None, None, True, None, infeasible=True)
        if r0.objective is not None:
            best = (r0.solution["machines"], r0.solution["alternatives"])
            ub = r0.objective
            lb = max(lb, r0.bound or 0.0)
        else:
            ub = math.inf
    probe = None
    forbidden_at = lambda C: None    # noqa: E731  (no Lagrangian fixings without the probe)
    cap = None
    integral = problem.is_integral
    if math.isfinite(ub) and ub - (math.ceil(lb - 1e-9) if integral else lb) > 1e-9 * max(1.0, ub):
        # Capacities of the knapsack probe are integers: the times themselves for integer data,
        # else floor(t * sc) (a relaxation: a schedule of makespan M has floored loads <= M * sc,
        # so a capacity c proven infeasible gives the bound (c + 1) / sc).
        if integral:
            sc = 1.0
            T = np.where(np.isfinite(problem.times), problem.times, -1).astype(np.int64)
        else:
            # capacity about min(50000, 2e7 / (n m)) (DP work per iteration n m C <= 2e7)
            sc = 10.0 ** math.floor(math.log10(max(1e-300, min(5e4, 2e7 / (n * m)) / ub)))
            T = np.where(np.isfinite(problem.times),
                         np.maximum(0.0, np.floor(problem.times * sc - 1e-6)), -1).astype(np.int64)
        stats["lagrangian_scale"] = sc

        def cap(v):
            """Largest capacity whose knapsacks admit every schedule of makespan < v."""
            return int(round(v)) - 1 if integral else int(math.ceil(v * sc - 1e-9)) - 1

        Tm = np.where(T >= 0, T, np.iinfo(np.int64).max).min(axis=1)
        lbs = int(max(Tm.max(), -(-int(Tm.sum()) // m)))   # trivial bound of the capacity data
        if integral:
            lbs = max(lbs, int(math.ceil(lb - 1e-9)))
        stats["lagrangian_iterations"] = 0
        # the Lagrangian heuristic ignores conflicts: off with them; its times in capacity units
        Pr = None if has_conf else (P if integral else np.where(P < 1e17, P * sc, 1e18))
        stats["lagrangian_heuristic"] = 0
        states = {}   # capacity C -> multipliers and step size carried from probe to probe at C
        fixes = {}    # capacity C -> (task, robot) pairs in no schedule of makespan < (C + 1) / sc
        lp_pool = {}  # capacity C -> its cover search had a complete pool for the LP branching
        #               (True) or went to branch and price ("bp")

        def closed():
            return lbs > cap(ub)

        def take(found):
            """Schedule of the Lagrangian heuristic; True when it lowers ub."""
            nonlocal best, ub
            if found is None:
                return False
            alts = [_best_alt(problem, i, int(r)) for i, r in enumerate(found)]
            val = rcmax_makespan(problem, found, alts)
            if val >= ub:
                return False
            if has_conf and check_rcmax(problem, {"machines": list(map(int, found)), "alternatives": alts}):
                return False   # the knapsacks ignore conflicts: such a schedule may violate one
            best, ub = (list(map(int, found)), alts), val
            stats["heuristic"] = ub
            stats["lagrangian_heuristic"] += 1
            return True

        def lprobe(C, budget, fresh=False):
            """Knapsack Lagrangian probe at capacity C: (proven C infeasible, schedule found by the
            Lagrangian heuristic or None). Raises lb (also by the free bound of the DP tables)
            and records the fixings at C. fresh: start from u = fastest time per task instead of
            the multipliers of earlier probes."""
            nonlocal lb, lbs
            st = states.get(C)
            if fresh:
                st = states[C] = {}
            elif st is None:
                st = {}
                near = [c for c in states if "u" in states[c]]
                if near:   # warm start from the nearest capacity probed before
                    st["u"] = np.array(states[min(near, key=lambda c: abs(c - C))]["u"])
                states[C] = st
            st["lb"] = lbs
            b = max(0.02, min(budget, deadline - time.perf_counter()))
            proven, fixed, g, iters, found = fast.lagrangian_probe_ls(T, C, b, int(seed), Pr, state=st)
            stats["lagrangian_iterations"] += int(iters)
            lbs = max(lbs, int(st.get("lb", 0)), C + 1 if proven else 0)
            lb = max(lb, lbs / sc)
            fixes[C] = fixed if C not in fixes else (fixes[C] | fixed)
            stats["lagrangian_bound"] = lbs / sc
            return proven, found

        def forbidden_at(C):
            """Pairs fixed for every schedule of makespan < (C + 1) / sc (fixings at C' >= C)."""
            masks = [f for c, f in fixes.items() if c >= C]
            if not masks:
                return None
            out = np.logical_or.reduce(masks)
            stats["fixed_pairs"] = int(out.sum())
            return out

        def probe(budget):
            """Top-down probe at C = cap(ub) (repeated while the Lagrangian heuristic improves ub);
            True when ub is proven optimal."""
            while True:
                if closed():
                    return True
                proven, found = lprobe(cap(ub), budget)
                if proven or closed():
                    return True
                if not take(found) or time.perf_counter() >= deadline:
                    return False

        def bisect(budget, per):
            """Lower bound by bisection on C in [lbs, cap(ub)]: a probe that proves C infeasible
            gives lbs = C + 1; a failed probe (no certificate found) moves the upper end down.
            True when ub is proven optimal."""
            t_end = min(deadline, time.perf_counter() + budget)
            hi = cap(ub)       # probed at the top-down step, not proven
            while time.perf_counter() < t_end:
                hi = min(hi, cap(ub))
                if closed():
                    return True
                if lbs >= hi:
                    break
                mid = (lbs + hi) // 2
                proven, found = lprobe(mid, min(per, t_end - time.perf_counter()))
                stats["bisection_probes"] = stats.get("bisection_probes", 0) + 1
                if take(found):
                    continue
                if not proven:
                    hi = mid
            return closed()

        def cover(C, budget, budget_bp):
            """Exact cover of near-optimal knapsack columns at capacity C (rcmax_cover) with the
            best multipliers of the probes at C: a schedule (taken) or a proof that C is
            infeasible (lbs = C + 1). True when either happened."""
            nonlocal lb, lbs
            t_call = time.perf_counter()
            end = min(deadline, t_call + budget)
            # multipliers: the better (relative gap -g / sum(u)) of the earlier probes' at C and
            # a fresh probe's (a warm start from other capacities can leave them worse: more
            # columns in each pool)
            # (skipped when the probes at C already started from the fastest times and ran until
            # their step size was spent: a fresh probe would repeat them; short once branch and
            # price is in use, whose own duals soon replace them)
            old = states.get(C) or {}
            if not (old.get("from_mins") and old.get("converged") and "u_best" in old):
                share = 0.03 if "bp" in lp_pool.values() else 0.1 if lbs >= C else 0.05
                proven, found = lprobe(C, min(share * time_limit, 0.3 * budget), fresh=True)
                if proven or take(found):
                    return True
            cands = [s for s in (old, states.get(C) or {}) if "u_best" in s]
            if not cands:
                return False
            u = min(cands, key=lambda s: -s["g_best"] / max(1e-300, float(np.sum(s["u_best"]))))["u_best"]
            if u is None:
                return False
            if end - time.perf_counter() <= 0.01:
                return False
            res = cover_search(T, C, u, end - time.perf_counter(), int(seed),
                               bp_time_limit=min(deadline, t_call + budget_bp) - time.perf_counter(),
                               params=params.cover)
            lp_pool[C] = "bp" if res.stats.get("cover_bp") else bool(res.stats.get("cover_lp_branch"))
            stats["cover_runs"] = stats.get("cover_runs", 0) + 1
            stats["cover_seconds"] = round(stats.get("cover_seconds", 0.0) + res.stats.get("cover_seconds", 0.0), 3)
            stats["cover_columns"] = res.stats.get("cover_columns")
            stats["cover_delta"] = res.stats.get("cover_delta")
            if res.stats.get("cover_bp"):
                stats["cover_bp_runs"] = stats.get("cover_bp_runs", 0) + 1
                stats["cover_bp_nodes"] = stats.get("cover_bp_nodes", 0) + res.stats.get("bp_nodes", 0)
            if res.stats.get("cover_decided_by"):
                stats.setdefault("cover_decided", []).append((C, res.stats["cover_decided_by"]))
            if res.infeasible:
                lbs = max(lbs, C + 1)
                lb = max(lb, lbs / sc)
                stats["lagrangian_bound"] = lbs / sc
                stats["cover_proofs"] = stats.get("cover_proofs", 0) + 1
                return True
            if res.assignment is not None and take(res.assignment):
                stats["cover_schedules"] = stats.get("cover_schedules", 0) + 1
                return True
            return False

        # short probe (easy instances are proven here); then the exact cover of near-optimal
        # knapsack columns from the bound up; then more local search in chunks, a quick probe
        # after each improvement; then a longer probe at the incumbent.
        done = probe(params.probe_share * time_limit)
        if not done and integral and not has_conf:
            # bottom-up, C = lb, lb + 1, ..., UB - 1: a schedule at C is optimal unless a C below
            # is still open (the lower bound is usually the optimum or one below), a pool proven
            # without cover raises the bound; the time left is split evenly over (at most three
            # of) the capacities still open
            t_cover = time.perf_counter()
            C = lbs
            tried = {}    # capacity -> budget of its last cover search
            while not done:
                # more time when the bound is already one below the incumbent: then only a
                # schedule is missing, which the later steps rarely find
                share = ((params.cover_share_lp if lp_pool.get(lbs) else params.cover_share_tight)
                         if lbs >= cap(ub) else params.cover_share)
                if "bp" in lp_pool.values():
                    share = params.cover_share_lp   # branch and price: its proofs and dives need the time
                left = t_cover + share * time_limit - time.perf_counter()
                C = max(C, lbs)
                if C > cap(ub) and lp_pool.get(lbs):
                    C = lbs      # back to the lowest open capacity, whose pool the LP branching
                    #              may settle with more time
                if left < 0.02 * time_limit or C > cap(ub):
                    break
                budget = left / min(3, cap(ub) - C + 1)
                if budget < 2 * tried.get(C, 0.0):
                    break      # a capacity is searched again only with twice the time of before
                tried[C] = budget
                # branch and price at the bound gets the longer share, split in two when the
                # capacity above is open too (a proof at the bound can take all of it; a
                # schedule one above is often found by its dive)
                left_bp = t_cover + params.cover_share_lp * time_limit - time.perf_counter()
                ub_before = ub
                if cover(C, budget, left_bp / min(2, cap(ub) - C + 1) if C == lbs else budget):
                    # a new incumbent is often proven by a short probe; after a proof at C the
                    # probe at the unchanged incumbent would only repeat itself
                    done = closed() or (ub < ub_before and probe(0.03 * time_limit))
                C += 1
        if not done and not has_conf and integral:
            # (shorter after the cover phase, which searches for schedules below ub itself)
            ls_end = min(deadline, time.perf_counter() + (0.05 if stats.get("cover_runs") else 0.25) * time_limit)
            chunk = 0
            while not done and time.perf_counter() < ls_end:
                mach = fast.iterated_local_search(P, min(0.1 * time_limit, ls_end - time.perf_counter()),
                                                  int(seed) + 1 + chunk, init=best[0],
                                                  target=_lb_target(problem, lb))
                chunk += 1
                alts = [_best_alt(problem, i, int(r)) for i, r in enumerate(mach)]
                val = rcmax_makespan(problem, mach, alts)
                if val < ub:
                    best, ub = (list(map(int, mach)), alts), val
                    stats["heuristic"] = ub
                    done = probe(0.03 * time_limit)
            stats["heuristic_chunks"] = chunk
        if not done:
            done = probe(0.1 * time_limit)
        if not done:
            done = bisect(0.1 * time_limit, 0.03 * time_limit)
        # fresh probes (u = fastest time per task) at the lowest capacities lbs .. cap(ub)
        bottom_end = time.perf_counter() + 0.5 * (deadline - time.perf_counter())
        fresh_probed = set()
        C = lbs
        while not done and C <= cap(ub) and C < lbs + 6 and time.perf_counter() < bottom_end:
            fresh_probed.add(C)
            proven, found = lprobe(C, 0.02 * time_limit, fresh=True)
            if take(found) or closed():
                break
            C += 1
        done = done or closed()
        # bottom-up (Åblad et al.; integer data): feasibility MILP at C = lb on the model reduced
        # by the fixings at C; infeasible -> lb = C + 1, next C; a schedule -> optimal.
        while integral and not done and ub - lbs >= 2 and time.perf_counter() < bottom_end:
            C = lbs
            if C not in fresh_probed:
                fresh_probed.add(C)
                proven, found = lprobe(C, 0.03 * time_limit, fresh=True)
                if take(found) or proven:
                    continue
            # objective: total work (steers HiGHS' LP and diving; the makespan is fixed at C)
            r = solve_milp(problem, time_limit=bottom_end - time.perf_counter(), seed=seed,
                           upper_bound=C, lower_bound=C, forbidden=forbidden_at(C), max_solutions=1,
                           work_costs=problem.opt_time)
            stats["milp_feasibility_runs"] = stats.get("milp_feasibility_runs", 0) + 1
            if r.status == Status.INFEASIBLE:
                lbs = C + 1
                lb = max(lb, float(lbs))
                stats["lagrangian_bound"] = lbs
                continue
            if r.objective is not None and r.objective < ub:
                best = (r.solution["machines"], r.solution["alternatives"])
                ub = r.objective
            break
        if closed():
            lb = max(lb, ub)
    if lb >= ub - 1e-9 * max(1, ub):
        return _result(problem, "lagrangian", t0, *best, ub, True, None, stats)
    # HiGHS on the model reduced by the fixings, restricted to schedules better than the
    # incumbent (integer data: makespan <= ub - 1; else <= ub, the fixings cover makespan < ub).
    # With the probe available it stops at its first (improving) solution, the probe is retried
    # at the new incumbent, and HiGHS restarts below it: a schedule found by HiGHS often makes
    # the probe's proof easy.
    stepwise = probe is not None
    stats["milp_runs"] = 0
    while True:
        remaining = deadline - time.perf_counter()
        if remaining <= 0.01:
            return _result(problem, "lagrangian", t0, *best, lb, False, "time", stats)
        top = None if not math.isfinite(ub) else (ub - 1 if integral else ub)
        low = (math.ceil(lb - 1e-9) if integral else lb) if lb > 0 else None
        # makespan fixed (integer data, lb = ub - 1): a feasibility MILP, with the total work as
        # objective to steer HiGHS (as in the bottom-up step)
        fixed_c = integral and top is not None and low is not None and low >= top
        r = solve_milp(problem, time_limit=remaining, seed=seed, upper_bound=top, lower_bound=low,
                       forbidden=forbidden_at(cap(ub)) if cap is not None and top is not None else None,
                       hint=best if not integral else None,
                       max_solutions=1 if stepwise else None,
                       work_costs=problem.opt_time if fixed_c else None)
        stats["milp_runs"] += 1
        stats["milp"] = r.status.value
        if r.status == Status.INFEASIBLE and best is not None:     # nothing better than ub
            return _result(problem, "lagrangian", t0, *best, ub, True, None, stats)
        improved = r.objective is not None and r.objective < ub - 1e-9 * max(1.0, ub)
        if improved:
            best = (r.solution["machines"], r.solution["alternatives"])
            ub = r.objective
        if r.objective is not None and r.objective <= (math.ceil(lb - 1e-9) if integral else lb) + 1e-9 * max(1, ub):
            return _result(problem, "lagrangian", t0, *best, ub, True, None, stats)
        if r.status == Status.OPTIMAL and r.objective is not None:
            # optimal on the reduced model, which holds every schedule better than the incumbent
            return _result(problem, "lagrangian", t0, *best, ub, True, None, stats)
        if not (stepwise and improved):
            break
        if probe(min(0.05 * time_limit, 0.3 * (deadline - time.perf_counter()))):
            return _result(problem, "lagrangian", t0, *best, ub, True, None, stats)
    if r.bound is not None and r.status != Status.INFEASIBLE:
        lb = max(lb, min(r.bound, ub))
    if best is None:
        return _result(problem, "lagrangian", t0, None, None, lb, False, "time", stats)
    return _result(problem, "lagrangian", t0, *best, lb, False, "time", stats)


def solve_heuristic(problem: RcmaxProblem, *, time_limit: float = 30.0, seed: int = 0) -> SolveResult:
    """Greedy + iterated local search only (no conflicts); bound = trivial bound."""
    from robocell.balancing import _rcmax_fast as fast
    t0 = time.perf_counter()
    if problem.conflicts:
        raise ValueError("the heuristic does not handle conflicts; use method='lagrangian' or 'cpsat'")
    if np.any(~np.isfinite(problem.times).any(axis=1)):
        return _result(problem, "heuristic", t0, None, None, None, True, None, infeasible=True)
    P = np.where(np.isfinite(problem.times), problem.times, 1e18)
    mach = fast.iterated_local_search(P, float(time_limit), int(seed))
    alts = [_best_alt(problem, i, int(r)) for i, r in enumerate(mach)]
    return _result(problem, "heuristic", t0, list(map(int, mach)), alts, _trivial_bound(problem),
                   False, "time")


METHODS = {"milp": solve_milp, "cpsat": solve_cpsat, "lagrangian": solve_lagrangian,
           "heuristic": solve_heuristic}


def solve_rcmax(problem: RcmaxProblem, *, method="auto", time_limit: float = 30.0, seed: int = 0,
                params=None) -> SolveResult:
    """Solve R||Cmax with alternatives and conflicts.

    method: "auto" (= "lagrangian"), "lagrangian" (dedicated exact method), "milp" (HiGHS),
    "cpsat" (OR-Tools CP-SAT), "heuristic" (iterated local search, no proof), or a callable.
    params: LagrangianParams (the lagrangian method's; the others have no tuning parameters),
    alone or in a tuple.
    Returns a SolveResult with objective = makespan and bound = proven lower bound.
    """
    lag = pick(params, LagrangianParams)      # StationError unless Params objects
    if method == "auto":
        method = "lagrangian"
    name, fn = resolve_method(method, METHODS, "rcmax")
    if fn is solve_lagrangian:
        return fn(problem, time_limit=time_limit, seed=seed, params=lag)
    return fn(problem, time_limit=time_limit, seed=seed)
