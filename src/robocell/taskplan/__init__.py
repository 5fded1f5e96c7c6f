"""robocell.taskplan: configurations per (task, robot), thesis section 1.3 "task planning".

    from robocell.taskplan import plan_tasks
    plan = plan_tasks(station)          # TaskPlan: reachability, configs[(task, robot)] (k, 6) rad
    find_conflicts(station, plan, models)   # optional: configuration pairs of two robots too close

Names are imported lazily so that `robocell --help` stays fast.
"""
from __future__ import annotations

_LAZY = {
    "plan_tasks": "robocell.taskplan.plan",
    "TaskPlan": "robocell.taskplan.plan",
    "Miss": "robocell.taskplan.plan",
    "DEFAULT_MAX_CONFIGS": "robocell.taskplan.plan",
    "rotation_samples": "robocell.taskplan.plan",
    "tilt_samples": "robocell.taskplan.plan",
    "task_frames": "robocell.taskplan.plan",
    "required_env_clearance": "robocell.taskplan.plan",
    "find_conflicts": "robocell.taskplan.conflicts",
    "Conflict": "robocell.taskplan.conflicts",
}

__all__ = sorted(_LAZY)


def __getattr__(name):
    if name in _LAZY:
        import importlib
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'robocell.taskplan' has no attribute {name!r}")
