"""Session fixtures of the kinematics tests: every catalog robot, plain and placed with a tool."""
import pytest
from _kin_helpers import ROBOTS, pose

from robocell.kinematics import build_robot_model
from robocell.robots import catalog


@pytest.fixture(scope="session")
def models():
    """Every catalog robot at the world origin with an empty tool."""
    return {n: build_robot_model(catalog.default_setup(n)) for n in ROBOTS}


@pytest.fixture(scope="session")
def placed_models():
    """Every catalog robot on a tilted base with a TCP offset and tool shapes."""
    from robocell.station.model import Shape, Tool
    T_ft = pose([0.1, -0.4, 0.3], [0.02, -0.03, 0.25])
    shapes = (Shape("gun", "cylinder", pose([0, 0, 0], [0, 0, 0.12]), radius=0.04, length=0.24),
              Shape("box", "box", pose([0.2, 0, 0], [0.05, 0, 0.08]), size=(0.06, 0.1, 0.05)))
    tool = Tool("gun", T_ft, shapes)
    base = pose([0.0, 0.0, 2.0], [1.5, -0.7, 0.3])
    return {n: build_robot_model(catalog.default_setup(n, T_world_base=base, tool=tool))
            for n in ROBOTS}
