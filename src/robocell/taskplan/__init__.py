"""robocell.taskplan: configurations per (task, robot), thesis section 1.3 "task planning".

    from robocell.taskplan import plan_tasks
    plan = plan_tasks(station)          # TaskPlan: reachability, configs[(task, robot)] (k, 6) rad
"""
from robocell.taskplan.plan import (DEFAULT_MAX_CONFIGS, Miss, TaskPlan, plan_tasks,
                                    rotation_samples, task_frames, tilt_samples)

__all__ = ["DEFAULT_MAX_CONFIGS", "Miss", "TaskPlan", "plan_tasks", "rotation_samples",
           "task_frames", "tilt_samples"]
