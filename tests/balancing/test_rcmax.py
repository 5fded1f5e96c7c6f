"""R||Cmax: every exact method against brute force on small random instances, independent checker."""
import itertools
import math
import os
from pathlib import Path

import numpy as np
import pytest

from robocell.balancing import RcmaxProblem, check_rcmax, rcmax_makespan, read_fanjul_ruiz, solve_rcmax
from robocell.errors import StationError
from robocell.result import Status


def brute_force(p: RcmaxProblem):
    """Enumerate every option per task (independent of the solvers)."""
    n, m = p.num_tasks, p.num_robots
    per_task = []
    for i in range(n):
        opts = []
        for r in range(m):
            k = 0
            while p.option_time((i, r, k)) is not None:
                opts.append((i, r, k))
                k += 1
        per_task.append(opts)
    conf = set(p.conflicts) | {(b, a) for a, b in p.conflicts}
    best = math.inf
    for combo in itertools.product(*per_task):
        if any((a, b) in conf for a, b in itertools.combinations(combo, 2)):
            continue
        loads = [0.0] * m
        for o in combo:
            loads[o[1]] += p.option_time(o)
        best = min(best, max(loads))
    return best


def random_problem(rng, n, m, with_alts, num_conf, integral=True):
    if with_alts:
        alts = [[[float(rng.integers(1, 20)) if integral else float(rng.uniform(1, 20))
                  for _ in range(int(rng.integers(0, 3)))] for _ in range(m)] for _ in range(n)]
        for i in range(n):
            if not any(alts[i]):
                alts[i][0] = [5.0]
        p0 = RcmaxProblem(np.zeros((n, m)), alternatives=alts)
    else:
        t = rng.integers(1, 20, size=(n, m)).astype(float)
        t[rng.random((n, m)) < 0.2] = np.inf
        t[np.arange(n), rng.integers(0, m, n)] = rng.integers(1, 20, n)
        if not integral:
            t = t + rng.random((n, m))
        p0 = RcmaxProblem(t)
    opts = list(zip(p0.opt_task.tolist(), p0.opt_robot.tolist(), p0.opt_alt.tolist()))
    conf = []
    for _ in range(num_conf):
        a, b = rng.choice(len(opts), 2, replace=False)
        if opts[a][0] != opts[b][0] and opts[a][1] != opts[b][1]:
            conf.append((opts[a], opts[b]))
    return RcmaxProblem(p0.times if not with_alts else np.zeros((n, m)),
                        alternatives=alts if with_alts else None, conflicts=tuple(conf))


@pytest.fixture(scope="module", autouse=True)
def compiled():
    """Compile the dedicated method's kernels first (numba, 10-20 s on a fresh machine), so
    that the time limits below measure the method and not the compiler."""
    rng = np.random.default_rng(0)
    for with_alts, integral in ((False, True), (True, False)):
        solve_rcmax(random_problem(rng, 5, 2, with_alts, 2, integral=integral),
                    method="lagrangian", time_limit=120.0)


@pytest.mark.parametrize("method", ["lagrangian", "milp", "cpsat"])
def test_exact_methods_match_brute_force(method):
    rng = np.random.default_rng(7)
    for k in range(12):
        p = random_problem(rng, int(rng.integers(2, 7)), int(rng.integers(1, 4)), k % 2 == 1,
                           int(rng.integers(0, 5)), integral=k % 3 != 2)
        bf = brute_force(p)
        r = solve_rcmax(p, method=method, time_limit=30.0, seed=k)
        if math.isinf(bf):
            assert r.status == Status.INFEASIBLE, (k, r)
            continue
        assert not check_rcmax(p, r.solution)
        assert rcmax_makespan(p, r.solution["machines"], r.solution["alternatives"]) == pytest.approx(r.objective)
        assert r.bound <= bf + 1e-6
        if method == "cpsat" and not p.is_integral:
            # times scaled to integer ms: within rounding of the optimum, bound still valid
            assert bf - 1e-9 <= r.objective <= bf + p.num_tasks * 1e-3
            continue
        assert r.status == Status.OPTIMAL, (k, r.status)
        assert r.objective == pytest.approx(bf, rel=1e-9), (k, method)


def test_heuristic_is_valid_and_bounded():
    rng = np.random.default_rng(3)
    t = rng.integers(1, 100, size=(60, 6)).astype(float)
    p = RcmaxProblem(t)
    r = solve_rcmax(p, method="heuristic", time_limit=0.3)
    assert not check_rcmax(p, r.solution)
    assert r.bound <= r.objective
    exact = solve_rcmax(p, method="lagrangian", time_limit=10)
    assert exact.objective <= r.objective
    assert exact.bound <= exact.objective


def test_checker_catches_violations():
    p = RcmaxProblem(np.array([[1.0, np.inf], [2.0, 3.0]]), conflicts=(((0, 0, 0), (1, 1, 0)),))
    assert check_rcmax(p, {"machines": [1, 0]})            # task 0 not allowed on robot 1
    assert check_rcmax(p, {"machines": [0, 1]})            # conflict pair both chosen
    assert not check_rcmax(p, {"machines": [0, 0]})
    assert rcmax_makespan(p, [0, 0]) == 3.0


def test_bad_input(tmp_path):
    f = tmp_path / "bad.txt"
    f.write_text("2 2 1\n2\n0 5 1 x\n0 1 1 2\n")
    with pytest.raises(StationError, match="line 3"):
        read_fanjul_ruiz(f)
    with pytest.raises(StationError, match="conflict"):
        RcmaxProblem(np.ones((2, 2)), conflicts=(((0, 0, 5), (1, 1, 0)),))


def _data_dir():
    d = Path(os.environ.get("ROBOCELL_DATA", Path(__file__).resolve().parents[3] / "shared" / "data"))
    return d / "rcmax_fanjul_ruiz"


@pytest.mark.skipif(not _data_dir().exists(), reason="../shared/data/rcmax_fanjul_ruiz not present "
                    "(set ROBOCELL_DATA)")
def test_fanjul_ruiz_instance_reaches_best_known():
    import csv
    d = _data_dir()
    bk = {r["file"]: r for r in csv.DictReader(open(d / "best_known.csv"))}
    name = "instancias100a120/241.txt"
    p = read_fanjul_ruiz(d / name)
    assert (p.num_tasks, p.num_robots) == (200, 40)
    r = solve_rcmax(p, time_limit=10)
    assert not check_rcmax(p, r.solution)
    assert r.objective == float(bk[name]["best_known"])
    assert r.status == Status.OPTIMAL


def test_rcmax_cli_json(tmp_path, capsys):
    import json
    from robocell.cli import main
    f = tmp_path / "p.json"
    f.write_text(json.dumps({"times": [[3, None], [2, 2], [4, 1]], "conflicts": [[[1, 0, 0], [2, 1, 0]]]}))
    assert main(["solve", "rcmax", str(f), "--json", "--time-limit", "2"]) == 0
    js = json.loads(capsys.readouterr().out)
    p = RcmaxProblem(np.array([[3, np.inf], [2, 2], [4, 1]], float), conflicts=(((1, 0, 0), (2, 1, 0)),))
    assert js["status"] == "optimal" and js["objective"] == brute_force(p) == 3.0
    assert not check_rcmax(p, js["solution"])


def _small_int_instance(rng):
    """Random integer R||Cmax instance, 4-7 tasks on 2-3 robots, some pairs not allowed: (n, m,
    times with inf, optimum by enumeration, times as int64 with -1 = not allowed)."""
    n, m = int(rng.integers(4, 8)), int(rng.integers(2, 4))
    t = rng.integers(1, 15, size=(n, m)).astype(float)
    t[rng.random((n, m)) < 0.2] = np.inf
    t[np.arange(n), rng.integers(0, m, n)] = rng.integers(1, 15, n)
    opt = min(v for _, v in _all_schedules(t))
    return n, m, t, opt, np.where(np.isfinite(t), t, -1).astype(np.int64)


def _all_schedules(t):
    """Every assignment (robot per task) of the (tasks, robots) matrix t (inf = not allowed)."""
    n, m = t.shape
    allowed = [[r for r in range(m) if np.isfinite(t[i, r])] for i in range(n)]
    for combo in itertools.product(*allowed):
        loads = np.zeros(m)
        for i, r in enumerate(combo):
            loads[r] += t[i, r]
        yield combo, loads.max()


def test_knapsack_on_reachable_loads_against_brute_force():
    """knapsack_dp (the DP over the reachable loads only, or over every capacity) against enumeration of all subsets,
    with float and integer profits, on weights that leave gaps between the reachable loads
    (1000-1100, as in one Fanjul-Peyro & Ruiz family) and weights that leave none; the robot's
    table in _knapsack_all is the best value within each capacity."""
    from robocell.balancing import _rcmax_fast as fast
    rng = np.random.default_rng(5)
    for k in range(60):
        cnt = int(rng.integers(0, 9))
        lo, hi = ((1000, 1100), (1, 30), (50, 60))[k % 3]
        ws = rng.integers(lo, hi + 1, size=cnt).astype(np.int64)
        cap = int(rng.integers(0, max(1, ws.sum()) + 5))
        integer = k % 2 == 0
        ps = rng.integers(1, 1000, size=cnt) if integer else rng.random(cnt)
        best = 0
        for mask in itertools.product((0, 1), repeat=cnt):
            sel = np.array(mask, dtype=bool)
            if ws[sel].sum() <= cap:
                best = max(best, ps[sel].sum())
        V = np.zeros(cap + 1, dtype=ps.dtype)
        keep = np.zeros((max(1, cnt), cap + 1), dtype=np.bool_)
        iv = np.empty((cnt + 1, 2), dtype=np.int64)
        take = np.zeros(max(1, cnt), dtype=np.bool_)
        neg = -(1 << 62) if integer else -np.inf
        val, load = fast.knapsack_dp(ws, ps, cnt, cap, V, keep, iv, take, neg)
        assert val == pytest.approx(best, abs=1e-9), (k, cnt, cap)
        assert ws[take[:cnt]].sum() == load <= cap
        assert ps[take[:cnt]].sum() == pytest.approx(val, abs=1e-9)
    # the probe's per-robot tables: best value within every capacity c <= C
    T = rng.integers(1000, 1100, size=(7, 2)).astype(np.int64)
    u = rng.random(7)
    C = 3150
    x = np.zeros((7, 2), dtype=np.int64)
    V = np.zeros((2, C + 1))
    keep = np.zeros((7, C + 1), dtype=np.bool_)
    fast._knapsack_all(T, C, u, x, V, keep)
    for r in range(2):
        for c in (0, 999, 1000, 2150, 2999, C):
            best = max(u[list(s)].sum() for q in range(8) for s in itertools.combinations(range(7), q)
                       if T[list(s), r].sum() <= c)
            assert V[r, c] == pytest.approx(best, abs=1e-12), (r, c)
        assert T[x[:, r] == 1, r].sum() <= C


def test_lagrangian_probe_certificates_against_enumeration():
    """Probe at every C around the optimum: 'proven' only when no schedule has makespan <= C, no
    schedule of makespan <= C uses a fixed pair, and a schedule found by the Lagrangian heuristic
    has makespan <= C."""
    from robocell.balancing import _rcmax_fast as fast
    rng = np.random.default_rng(11)
    for k in range(10):
        n, m = int(rng.integers(4, 8)), int(rng.integers(2, 4))
        t = rng.integers(1, 15, size=(n, m)).astype(float)
        t[rng.random((n, m)) < 0.2] = np.inf
        t[np.arange(n), rng.integers(0, m, n)] = rng.integers(1, 15, n)
        scheds = list(_all_schedules(t))
        opt = min(v for _, v in scheds)
        T = np.where(np.isfinite(t), t, -1).astype(np.int64)
        P = np.where(np.isfinite(t), t, 1e18)
        for C in range(int(opt) - 3, int(opt) + 2):
            proven, fixed, g, it, found = fast.lagrangian_probe_ls(T, C, 0.2, k, P)
            if proven:
                assert opt > C, (k, C)
            for combo, v in scheds:
                if v <= C:
                    assert not any(fixed[i, r] for i, r in enumerate(combo)), (k, C)
            if found is not None:
                loads = np.zeros(m)
                for i, r in enumerate(found):
                    assert np.isfinite(t[i, r])
                    loads[r] += t[i, r]
                assert loads.max() <= C


def test_vnd_never_worsens_and_stays_valid():
    from robocell.balancing import _rcmax_fast as fast
    rng = np.random.default_rng(5)
    for k in range(20):
        n, m = int(rng.integers(5, 30)), int(rng.integers(2, 6))
        t = rng.integers(1, 50, size=(n, m)).astype(float)
        t[rng.random((n, m)) < 0.3] = np.inf
        t[np.arange(n), rng.integers(0, m, n)] = rng.integers(1, 50, n)
        P = np.where(np.isfinite(t), t, 1e18)
        a = np.array([int(rng.choice(np.nonzero(np.isfinite(t[i]))[0])) for i in range(n)], dtype=np.int64)
        loads = np.zeros(m)
        for i, r in enumerate(a):
            loads[r] += t[i, r]
        before = loads.max()
        fast.vnd(P, a, loads)
        check = np.zeros(m)
        for i, r in enumerate(a):
            assert np.isfinite(t[i, r])
            check[r] += t[i, r]
        assert np.allclose(check, loads)
        assert loads.max() <= before + 1e-9


def test_lagrangian_matches_highs_on_medium_instances():
    """Instances too large for brute force (12-16 tasks, 3-4 robots; some with alternatives):
    the dedicated method and HiGHS must agree on the proven optimum."""
    rng = np.random.default_rng(21)
    for k in range(6):
        n, m = int(rng.integers(12, 17)), int(rng.integers(3, 5))
        if k % 2:
            alts = [[[float(rng.integers(5, 40)) for _ in range(int(rng.integers(0, 3)))]
                     for _ in range(m)] for _ in range(n)]
            for i in range(n):
                if not any(alts[i]):
                    alts[i][0] = [20.0]
            p = RcmaxProblem(np.zeros((n, m)), alternatives=alts)
        else:
            t = rng.integers(5, 40, size=(n, m)).astype(float)
            t[rng.random((n, m)) < 0.25] = np.inf
            t[np.arange(n), rng.integers(0, m, n)] = rng.integers(5, 40, n)
            p = RcmaxProblem(t)
        a = solve_rcmax(p, method="lagrangian", time_limit=5, seed=k)
        b = solve_rcmax(p, method="milp", time_limit=20, seed=k)
        assert not check_rcmax(p, a.solution)
        assert a.status == Status.OPTIMAL and b.status == Status.OPTIMAL, (k, a.status, b.status)
        assert a.objective == pytest.approx(b.objective), k


def test_probe_free_lower_bound_is_valid():
    """The bound read off the knapsack tables of a probe at C (every c <= C) never exceeds the
    optimum (enumeration), whatever C the probe runs at."""
    from robocell.balancing import _rcmax_fast as fast
    rng = np.random.default_rng(13)
    hit = 0
    for k in range(12):
        n, m, t, opt, T = _small_int_instance(rng)
        for C in range(int(opt) - 2, int(opt) + 6):
            st = {"lb": 0}
            fast.lagrangian_probe_ls(T, C, 0.1, k, None, state=st)
            assert st["lb"] <= opt, (k, C, st["lb"], opt)
            hit += st["lb"] > 0
    assert hit > 0   # the free bound is not always trivial


def test_lagrangian_bound_valid_when_not_proven():
    """Time limits too short to prove: the reported bound (Lagrangian bisection / feasibility
    MILPs) stays <= the optimum found by HiGHS with a long limit, and the solution is valid."""
    rng = np.random.default_rng(17)
    for k in range(4):
        n, m = 40, 4
        base = rng.integers(20, 60, size=n)
        t = (base[:, None] + rng.integers(0, 6, size=(n, m))).astype(float)   # correlated jobs
        p = RcmaxProblem(t)
        exact = solve_rcmax(p, method="milp", time_limit=60, seed=k)
        assert exact.status == Status.OPTIMAL
        for tl in (0.3, 1.0):
            r = solve_rcmax(p, method="lagrangian", time_limit=tl, seed=k)
            assert not check_rcmax(p, r.solution)
            assert r.bound <= exact.objective + 1e-9, (k, tl, r.bound, exact.objective)
            assert r.objective >= exact.objective - 1e-9


def test_milp_feasibility_with_work_costs_against_enumeration():
    """MILP with the makespan fixed at C and the total work as objective (the bottom-up step):
    a schedule of makespan <= C exactly when enumeration has one."""
    from robocell.balancing.rcmax import solve_milp
    rng = np.random.default_rng(19)
    for k in range(8):
        n, m = int(rng.integers(4, 8)), int(rng.integers(2, 4))
        t = rng.integers(1, 15, size=(n, m)).astype(float)
        p = RcmaxProblem(t)
        opt = min(v for _, v in _all_schedules(t))
        for C in (opt - 1, opt, opt + 1):
            r = solve_milp(p, time_limit=10, upper_bound=C, lower_bound=C, max_solutions=1,
                           work_costs=p.opt_time)
            if C < opt:
                assert r.status == Status.INFEASIBLE, (k, C)
            else:
                assert r.objective is not None and r.objective <= C + 1e-9, (k, C, r.status)
                assert not check_rcmax(p, r.solution)
                if C == opt:   # lower_bound = C is then a true bound and is what is reported
                    assert r.bound == C and r.status == Status.OPTIMAL


def test_lagrangian_on_non_integer_times():
    """Non-integer times: the probe runs on floor(t * scale) (a relaxation); its bound stays <= the
    HiGHS optimum, beats the trivial bound on correlated instances, and the method still proves
    the optimum (same value as HiGHS)."""
    from robocell.balancing.rcmax import _trivial_bound
    rng = np.random.default_rng(23)
    better = 0
    for k in range(4):
        n, m = 14, 3
        base = rng.uniform(2.0, 9.0, size=n)
        t = base[:, None] + rng.uniform(0.0, 0.8, size=(n, m))
        t[rng.random((n, m)) < 0.15] = np.inf
        t[np.arange(n), rng.integers(0, m, n)] = base + 0.3
        p = RcmaxProblem(t)
        assert not p.is_integral
        exact = solve_rcmax(p, method="milp", time_limit=60, seed=k)
        assert exact.status == Status.OPTIMAL
        r = solve_rcmax(p, method="lagrangian", time_limit=10, seed=k)
        assert not check_rcmax(p, r.solution)
        assert r.status == Status.OPTIMAL
        assert r.objective == pytest.approx(exact.objective, rel=1e-9)
        lag = r.stats.get("lagrangian_bound")
        if lag is not None:
            assert lag <= exact.objective + 1e-9
            better += lag > _trivial_bound(p) + 1e-9
        short = solve_rcmax(p, method="lagrangian", time_limit=0.2, seed=k)
        assert not check_rcmax(p, short.solution)
        assert short.bound <= exact.objective + 1e-9
    assert better > 0


def test_lagrangian_with_many_conflicts_matches_brute_force():
    """Dense conflicts among the fast options (the knapsack probe ignores conflicts, so every
    schedule it or its heuristic proposes must be re-checked): valid, optimal, bound <= optimum."""
    rng = np.random.default_rng(29)
    for k in range(16):
        n, m = int(rng.integers(4, 7)), int(rng.integers(2, 4))
        p = random_problem(rng, n, m, k % 2 == 1, 14, integral=k % 4 != 3)
        bf = brute_force(p)
        r = solve_rcmax(p, method="lagrangian", time_limit=5.0, seed=k)
        if math.isinf(bf):
            assert r.status == Status.INFEASIBLE, k
            continue
        assert not check_rcmax(p, r.solution), k
        assert r.bound <= bf + 1e-6, k
        assert r.status == Status.OPTIMAL and r.objective == pytest.approx(bf, rel=1e-9), (k, r.objective, bf)


def _probe_multipliers(T, C, seed):
    """Multipliers of a short Lagrangian probe at C (its best, else its last)."""
    from robocell.balancing import _rcmax_fast as fast
    st = {}
    fast.lagrangian_probe_ls(T, C, 0.05, seed, None, state=st)
    return st.get("u_best", st.get("u", np.ones(T.shape[0])))


def test_cover_search_against_enumeration():
    """Exact cover of near-optimal knapsack columns at every C around the optimum, with the
    probe's multipliers, random ones and all-zero ones (any u is valid): a schedule it returns has
    every load <= C (checked here), 'infeasible' only when enumeration finds no schedule <= C, and
    with a pool large enough to be complete it finds a schedule whenever one exists. Small pools
    (escalation path) stay valid."""
    from robocell.balancing.params import CoverParams
    from robocell.balancing.rcmax_cover import cover_search
    direct = CoverParams().complete_direct
    rng = np.random.default_rng(17)
    for k in range(12):
        n, m, t, opt, T = _small_int_instance(rng)
        for C in range(int(opt) - 3, int(opt) + 2):
            for u in (_probe_multipliers(T, C, k), rng.uniform(0, 20, n), np.zeros(n)):
                for targets in ((10 ** 6,), (2, 4, 8)):
                    r = cover_search(T, C, u, 5.0, seed=k, targets=targets, direct=0 if len(targets) > 1 else direct)
                    if r.assignment is not None:
                        loads = np.zeros(m)
                        for i, rob in enumerate(r.assignment):
                            assert np.isfinite(t[i, rob]), (k, C)
                            loads[rob] += t[i, rob]
                        assert loads.max() <= C, (k, C)
                    if r.infeasible:
                        assert opt > C, (k, C)
                        assert r.assignment is None
                    if targets == (10 ** 6,) and opt <= C:
                        assert r.assignment is not None, (k, C, r.stats)


def test_exact_cover_dfs_and_cpsat_against_enumeration():
    """The three exact cover searches of rcmax_cover (DFS, CP-SAT, LP branching) on random
    column pools: a cover found is one (each task once, one column per robot), and 'none' agrees
    with enumerating one column per robot. Deficiencies are built consistently (kp_i - u(S)), as
    the DFS's pruning and the LP's deficiency row need."""
    import time as _time

    from robocell.balancing.rcmax_cover import _cpsat_cover, _exact_cover, _lp_branch_cover
    rng = np.random.default_rng(3)
    for k in range(80):
        n, m = int(rng.integers(3, 9)), int(rng.integers(2, 4))
        u = rng.integers(1, 10, n)
        cols = []
        for _ in range(int(rng.integers(3, 25))):
            cols.append((int(rng.integers(0, m)), sorted(rng.choice(n, int(rng.integers(0, 4)), replace=False).tolist())))
        if k % 3 == 0:    # plant a cover
            perm = rng.permutation(n)
            for i, part in enumerate(np.array_split(perm, m)):
                cols.append((i, sorted(part.tolist())))
        robot = np.array([c[0] for c in cols], dtype=np.int64)
        starts = np.zeros(len(cols) + 1, dtype=np.int64)
        starts[1:] = np.cumsum([len(c[1]) for c in cols])
        out_jobs = np.array([j for c in cols for j in c[1]] + [0], dtype=np.int64)
        val = np.array([u[c[1]].sum() for c in cols])
        kp = np.array([max([v for v, c in zip(val, cols) if c[0] == i], default=0) for i in range(m)])
        defs = kp[robot] - val
        delta = int(kp.sum() - u.sum())
        by_robot = [[q for q, c in enumerate(cols) if c[0] == i] for i in range(m)]
        exists = any(sorted(j for q in combo for j in cols[q][1]) == list(range(n))
                     for combo in itertools.product(*by_robot))
        for res in (_exact_cover(n, m, len(cols), out_jobs, starts, robot, defs, delta, _time.perf_counter() + 5),
                    _cpsat_cover(n, m, len(cols), out_jobs, starts, robot, k, _time.perf_counter() + 5),
                    _lp_branch_cover(n, m, len(cols), out_jobs, starts, robot, defs, delta, _time.perf_counter() + 5)):
            status, chosen = res
            assert status != -1
            assert (status == 1) == exists, k
            if status == 1:
                assert sorted(robot[chosen].tolist()) == list(range(m))
                assert sorted(j for q in chosen for j in cols[q][1]) == list(range(n))


def _check_schedule(t, assignment, C):
    """Every task on an allowed robot and every load <= C, recomputed from the times."""
    loads = np.zeros(t.shape[1])
    for i, rob in enumerate(assignment):
        assert 0 <= rob < t.shape[1] and np.isfinite(t[i, rob])
        loads[rob] += t[i, rob]
    assert loads.max() <= C


def test_branch_and_price_against_enumeration():
    """rcmax_bp at every C around the optimum (small random instances, some pairs not allowed),
    without and with the dive and with seed columns: with time enough it always decides, a
    schedule it returns is checked here, 'infeasible' only when enumeration finds no schedule."""
    from robocell.balancing.rcmax_bp import bp_search
    rng = np.random.default_rng(23)
    for k in range(25):
        n, m, t, opt, T = _small_int_instance(rng)
        for C in range(int(opt) - 2, int(opt) + 2):
            for dive in (0.0, 0.3, 1.0):
                seed = None
                if k % 2:   # a few seed columns: single tasks that fit
                    pairs = [(j, r) for j in range(n) for r in range(m) if 0 <= T[j, r] <= C]
                    seed = (len(pairs), np.array([j for j, _ in pairs]), np.arange(len(pairs) + 1),
                            np.array([r for _, r in pairs]))
                res = bp_search(T, C, 10.0, columns=seed, dive_share=dive)
                if opt <= C:
                    assert res.assignment is not None, (k, C, dive, res.stats)
                    _check_schedule(t, res.assignment, C)
                else:
                    assert res.infeasible and res.assignment is None, (k, C, dive, res.stats)


def test_branch_and_price_against_highs():
    """rcmax_bp on medium random instances (20-30 tasks, 3-5 robots: the tree branches) at the
    optimum of HiGHS's MILP and one below: a checked schedule at the optimum, a proof below."""
    from robocell.balancing.rcmax_bp import bp_search
    rng = np.random.default_rng(5)
    for k in range(4):
        p = random_problem(rng, int(rng.integers(20, 31)), int(rng.integers(3, 6)), False, 0)
        ref = solve_rcmax(p, method="milp", time_limit=30)
        assert ref.status == Status.OPTIMAL
        T = np.where(np.isfinite(p.times), p.times, -1).astype(np.int64)
        opt = int(round(ref.objective))
        at = bp_search(T, opt, 30.0)
        assert at.assignment is not None, (k, at.stats)
        _check_schedule(p.times, at.assignment, opt)
        below = bp_search(T, opt - 1, 30.0)
        assert below.infeasible and below.assignment is None, (k, below.stats)


def test_cover_search_branch_and_price_path():
    """cover_search goes to branch and price when the complete pool is too large for the LP
    branching (forced here with a limit of 0 columns): same answers as enumeration."""
    from robocell.balancing import rcmax_cover
    from robocell.balancing.params import CoverParams
    prm = CoverParams(lp_max_columns=0)
    rng = np.random.default_rng(29)
    for k in range(10):
        n, m, t, opt, T = _small_int_instance(rng)
        for C in range(int(opt) - 2, int(opt) + 2):
            u = _probe_multipliers(T, C, k)
            r = rcmax_cover.cover_search(T, C, u, 5.0, seed=k, direct=0, bp_time_limit=10.0,
                                         params=prm)
            if r.stats.get("cover_delta", -1) >= 0:
                assert r.stats["cover_bp"], (k, C, r.stats)
            if opt <= C:
                assert r.assignment is not None, (k, C, r.stats)
                _check_schedule(t, r.assignment, C)
            else:
                assert r.infeasible and r.assignment is None, (k, C, r.stats)
