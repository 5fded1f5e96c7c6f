"""Point-to-point motions: certified straight moves or OMPL plans, controller-like timing
(synchronized PTP, TOPP-RA), motion-time matrices.

    from robocell.motion import plan_motion, ptp_time, Motion
    m = plan_motion(world, "R1", q0, q1); m.duration; m.q_at(0.5); t, Q = m.sample(0.01)

User documentation: docs/geometry.md.
"""
from robocell.motion.motion import Motion, ptp_motion, static_motion
from robocell.motion.timing import (ScalarProfile, ptp_lower_bound, ptp_time, ptp_times,
                                    sync_ptp_profile, toppra_timing)
from robocell.motion.planner import PLANNERS, plan_motion, refine_ptp, shortcut
from robocell.motion.matrix import MotionTimeMatrix, reverse_motion
from robocell.motion.checks import MotionPairCheck, check_motion_pair

__all__ = ["Motion", "plan_motion", "ptp_time", "ptp_times", "ptp_lower_bound", "sync_ptp_profile",
           "ptp_motion", "static_motion", "toppra_timing", "ScalarProfile", "PLANNERS", "shortcut",
           "refine_ptp",
           "MotionTimeMatrix", "reverse_motion", "check_motion_pair", "MotionPairCheck"]
