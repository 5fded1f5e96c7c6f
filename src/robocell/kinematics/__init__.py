"""robocell.kinematics: forward kinematics (compiled chain + Pinocchio), analytic OPW IK, link
capsules and certified motion bounds of the catalog robots.

    from robocell.kinematics import RobotModel, build_robot_model
    model = build_robot_model(setup)          # setup: robocell.station.model.RobotSetup
    data = model.create_data()
    model.fk(q, data); model.link_poses(q, data); model.capsules_world(q, data); model.ik(T)
"""
from robocell.kinematics.capsules import Capsule
from robocell.kinematics.model import RobotData, RobotModel, build_robot_model
from robocell.kinematics.opw import OPWParameters

__all__ = ["RobotModel", "RobotData", "Capsule", "OPWParameters", "build_robot_model"]
