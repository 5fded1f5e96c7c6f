"""robocell.sync: synchronization points, interlock policies, execution simulator.

Plain-data API (no robot geometry needed; see docs/sync.md):

    synchronize(durations, zones, orders, starts, *, stop_time, comm_time, method="greedy"|"milp")
        -> SyncPlan        fewest signal/wait pairs that keep every zone order (thesis model 3.2)
    check_sync(durations, zones, orders, starts, points) -> list[str]   independent checker
    sync_cycle_time(durations, points, *, stop_time, comm_time) -> (starts, cycle_time)
    simulate(durations, zones, policy="fixed_order"|"fifo"|"timed", *, orders, sync, starts,
             perturbation=0.1, runs=1000, seed=0, stop_time, comm_time, kinds) -> SimulationResult
    robustness(...) -> dict    the plan.json "robustness" block (fixed order vs FIFO)
    fifo_schedule(durations, zones, *, stop_time, comm_time) -> (starts, orders, cycle) | None
                               nominal permissive-FIFO execution (the baseline); None = deadlock
    from_plan(plan) -> dict    the plain-data arguments (durations, kinds, zones, orders, starts)
                               of a plan.json dict
"""
from robocell.sync.check import check_sync, sync_cycle_time
from robocell.sync.problem import SyncInput, from_plan, normalize
from robocell.sync.simulate import POLICIES, SimulationResult, fifo_schedule, simulate
from robocell.sync.synchronize import METHODS, SyncPlan, SyncPoint, synchronize


def robustness(durations, zones, *, orders=None, sync=None, starts=None, perturbation: float = 0.1,
               runs: int = 1000, seed: int = 0, stop_time: float = 0.0, comm_time: float = 0.0,
               kinds=None, policies=("fixed_order", "fifo")) -> dict:
    """Simulate each policy on the same perturbed durations; return the plan.json block
    ``{"perturbation", "runs", "seed", "policies": {policy: SimulationResult.to_json()}}``."""
    out = {}
    for policy in policies:
        res = simulate(durations, zones, policy, orders=orders, sync=sync, starts=starts,
                       perturbation=perturbation, runs=runs, seed=seed, stop_time=stop_time,
                       comm_time=comm_time, kinds=kinds)
        out[policy] = res.to_json()
    return {"perturbation": perturbation, "runs": runs, "seed": seed, "policies": out}


__all__ = ["synchronize", "SyncPlan", "SyncPoint", "METHODS", "check_sync", "sync_cycle_time",
           "simulate", "SimulationResult", "POLICIES", "robustness", "SyncInput", "normalize", "from_plan", "fifo_schedule"]
