"""Collision and distance (coal + compiled capsules), certified continuous checks.

    from robocell.geometry import CollisionWorld
    world = CollisionWorld(station, models); data = world.create_data()
    world.env_distance("R1", q, data); world.check_segment_env("R1", q0, q1)

User documentation: docs/geometry.md.
"""
from robocell.geometry.world import CheckResult, CollisionWorld, PairCheckResult, WorldData
from robocell.geometry.continuous import (DEFAULT_TOL, check_segment_env, check_segment_pair,
                                          uniform_grid_count, uniform_sample_count)
from robocell.geometry.capsules import capsule_distance_matrix, segment_distance

__all__ = ["CollisionWorld", "WorldData", "CheckResult", "PairCheckResult", "check_segment_env",
           "check_segment_pair", "uniform_sample_count", "uniform_grid_count", "DEFAULT_TOL",
           "capsule_distance_matrix", "segment_distance"]
