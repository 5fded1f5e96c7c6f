"""The station: the frozen input of every stage.

Frames: `T_a_b` is the 4x4 homogeneous pose of frame b in frame a; the world frame is the cell floor
(z up). Units: m, s, rad.

Task frame convention: `T_world_task` places the tool centre point (TCP). Its z axis is the tool
approach direction (the direction the tool points, into the surface). A robot performs the task when
its TCP frame equals `T_world_task` rotated about its own z axis by an angle in `rot_range`
(sampled with `rot_step`). Inspection tasks additionally allow the view direction to tilt inside a
cone of half-angle `cone_angle` (sampled with `cone_step`) at the stand-off distance `standoff`
from the feature at `feature_point`.

The loader (`robocell.station.io`) validates files and builds these objects; algorithms never mutate
them.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

ShapeKind = Literal["box", "cylinder", "sphere", "capsule", "mesh"]


@dataclass(frozen=True, eq=False)
class Shape:
    """A collision shape placed at `T` (in the frame of its owner: world, or robot flange for tools).

    box: size = (x, y, z) full lengths; cylinder/capsule: radius, length along local z, centred;
    sphere: radius; mesh: mesh_path (STL/OBJ/GLB), scale, vertices/faces loaded by the loader.
    """
    name: str
    kind: ShapeKind
    T: np.ndarray                       # (4, 4)
    size: tuple[float, float, float] | None = None
    radius: float | None = None
    length: float | None = None
    mesh_path: str | None = None
    vertices: np.ndarray | None = None  # (n, 3) in the shape frame, meshes only
    faces: np.ndarray | None = None     # (m, 3) int
    role: str = "obstacle"              # "part", "fixture", "clamp", "floor", "obstacle"


@dataclass(frozen=True, eq=False)
class Tool:
    name: str
    T_flange_tcp: np.ndarray            # (4, 4) TCP offset from the robot flange
    shapes: tuple[Shape, ...] = ()      # collision shapes in the flange frame


@dataclass(frozen=True, eq=False)
class RobotSetup:
    """One robot in the cell: a catalog model (or URDF) placed at a base pose with a tool."""
    name: str
    model: str                          # catalog name (see `robocell robots`) or a URDF path
    T_world_base: np.ndarray            # (4, 4)
    tool: Tool
    q_min: np.ndarray                   # (6,) rad
    q_max: np.ndarray                   # (6,) rad
    qd_max: np.ndarray                  # (6,) rad/s
    qdd_max: np.ndarray                 # (6,) rad/s^2
    q_home: np.ndarray                  # (6,) rad
    urdf_path: str | None = None        # set when `model` is a URDF file


@dataclass(frozen=True, eq=False)
class Task:
    name: str
    T_world_task: np.ndarray            # (4, 4) TCP target; z = approach direction
    process_time: dict[str, float]      # robot name -> seconds ("*" = any robot)
    allowed_robots: tuple[str, ...] | None = None   # None: every robot
    rot_range: tuple[float, float] = (0.0, 0.0)     # rad, rotation about the tool z axis
    rot_step: float = np.pi / 6                      # rad
    group: str | None = None
    kind: Literal["weld", "seal", "inspect"] = "weld"
    standoff: float = 0.0               # inspection: camera distance to the feature (m)
    cone_angle: float = 0.0             # inspection: half-angle of allowed view directions (rad)
    cone_step: float = 0.0              # inspection: tilt sampling step (rad); 0 = axis only

    def time_for(self, robot: str) -> float:
        if robot in self.process_time:
            return self.process_time[robot]
        return self.process_time["*"]

    @property
    def position(self) -> np.ndarray:
        return self.T_world_task[:3, 3]

    @property
    def approach(self) -> np.ndarray:
        return self.T_world_task[:3, 2]

    @property
    def feature_point(self) -> np.ndarray:
        """Inspection: the point looked at, `standoff` m along the approach from the TCP (world);
        for other tasks (standoff 0) the TCP position itself."""
        return self.T_world_task[:3, 3] + self.standoff * self.T_world_task[:3, 2]


@dataclass(frozen=True)
class Precedence:
    before: str
    after: str
    same_robot: bool | None = None      # True: same robot required; False: different; None: either


@dataclass(frozen=True)
class Requirements:
    clearance_robot_robot: float = 0.02     # m
    clearance_robot_env: float = 0.01       # m
    sync_stop_time: float = 0.15            # s, a robot's stop + restart when it waits on a signal
    sync_comm_time: float = 0.05            # s, PLC communication per synchronization point


@dataclass(frozen=True, eq=False)
class Station:
    name: str
    robots: tuple[RobotSetup, ...]
    environment: tuple[Shape, ...]
    tasks: tuple[Task, ...]
    precedences: tuple[Precedence, ...] = ()
    requirements: Requirements = field(default_factory=Requirements)
    description: str = ""
    source: str | None = None           # file it was loaded from, or "builtin:<name>"

    def robot(self, name: str) -> RobotSetup:
        for r in self.robots:
            if r.name == name:
                return r
        raise KeyError(name)

    def task(self, name: str) -> Task:
        for t in self.tasks:
            if t.name == name:
                return t
        raise KeyError(name)

    @property
    def robot_names(self) -> tuple[str, ...]:
        return tuple(r.name for r in self.robots)

    @property
    def task_names(self) -> tuple[str, ...]:
        return tuple(t.name for t in self.tasks)

    def allowed(self, task: Task) -> tuple[str, ...]:
        return task.allowed_robots if task.allowed_robots is not None else self.robot_names
