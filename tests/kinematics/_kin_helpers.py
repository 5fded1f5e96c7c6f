"""Shared helpers of the kinematics tests (unique module name: tests are not packages)."""
import numpy as np

from robocell.robots import catalog
from robocell.robots.urdf_table import default_data_dir, rpy_matrix

DATA = default_data_dir()
ROBOTS = catalog.robot_names()


def pose(rpy, xyz):
    T = np.eye(4)
    T[:3, :3] = rpy_matrix(rpy)
    T[:3, 3] = xyz
    return T
