"""robocell.kinematics: forward kinematics (compiled chain + Pinocchio), analytic OPW IK, link
capsules and certified motion bounds of the catalog robots.

    from robocell.kinematics import RobotModel, build_robot_model
    model = build_robot_model(setup)          # setup: robocell.station.model.RobotSetup
    data = model.create_data()
    model.fk(q, data); model.link_poses(q, data); model.capsules_world(q, data); model.ik(T)

The model module (Pinocchio, numba) is imported on first use, so that reading the catalog (and
the CLI) stays fast.
"""
from robocell.kinematics.capsules import Capsule
from robocell.kinematics.opw import OPWParameters

__all__ = ["RobotModel", "RobotData", "Capsule", "OPWParameters", "build_robot_model"]


def __getattr__(name):
    if name in ("RobotModel", "RobotData", "build_robot_model"):
        from robocell.kinematics import model
        return getattr(model, name)
    raise AttributeError(f"module 'robocell.kinematics' has no attribute {name!r}")
