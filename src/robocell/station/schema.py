"""The station file format: pydantic models that validate a YAML/JSON station file.

These models describe the *file* (what a user writes); `robocell.station.io` turns a validated file
into the frozen `robocell.station.model` objects. The JSON Schema shipped in the package
(`station.schema.json`) is exported from these models (`python -m robocell.station.schema` rewrites
it; a test checks that it is current).

Units: m, s, rad. Keys ending in `_deg` take degrees instead of radians (give one of the two forms).
Every model forbids unknown keys, so a typo is an error, not a silently ignored setting.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Literal, Union

from pydantic import BaseModel, ConfigDict, Field, model_validator

SCHEMA_PATH = Path(__file__).with_name("station.schema.json")

# Limits of sane values (every number must also be finite: NaN and infinity are refused).
MAX_COORD = 100.0        # m: positions lie within +-100 m of the world origin
MAX_LENGTH = 200.0       # m: sizes, radii, lengths, stand-off distances
MAX_DIRECTION = 1e6      # components of direction vectors (need not be unit length)
MAX_ANGLE = 100.0        # rad: angles and joint values (about 16 turns)
MAX_ANGLE_DEG = 6000.0   # deg: the same in degrees
MAX_CLEARANCE = 1.0      # m: required clearances
MAX_TIME = 1e5           # s: process and synchronization times
MAX_SCALE = 1e3          # factor of mesh vertices and CSV positions
MAX_NAME = 100           # characters of a name

Coord = Annotated[float, Field(ge=-MAX_COORD, le=MAX_COORD)]
Direction = Annotated[float, Field(ge=-MAX_DIRECTION, le=MAX_DIRECTION)]
Angle = Annotated[float, Field(ge=-MAX_ANGLE, le=MAX_ANGLE)]
AngleDeg = Annotated[float, Field(ge=-MAX_ANGLE_DEG, le=MAX_ANGLE_DEG)]
Vec3 = Annotated[list[Coord], Field(min_length=3, max_length=3)]
Dir3 = Annotated[list[Direction], Field(min_length=3, max_length=3)]
Rot3 = Annotated[list[Angle], Field(min_length=3, max_length=3)]
Rot3Deg = Annotated[list[AngleDeg], Field(min_length=3, max_length=3)]
Vec4 = Annotated[list[Direction], Field(min_length=4, max_length=4)]
Vec6 = Annotated[list[Angle], Field(min_length=6, max_length=6)]
Vec6Deg = Annotated[list[AngleDeg], Field(min_length=6, max_length=6)]
Range2 = Annotated[list[Angle], Field(min_length=2, max_length=2)]
Range2Deg = Annotated[list[AngleDeg], Field(min_length=2, max_length=2)]
PositiveFloat = Annotated[float, Field(gt=0)]
NonNegFloat = Annotated[float, Field(ge=0)]
Length = Annotated[float, Field(gt=0, le=MAX_LENGTH)]
NonNegLength = Annotated[float, Field(ge=0, le=MAX_LENGTH)]
Time = Annotated[float, Field(gt=0, le=MAX_TIME)]
NonNegTime = Annotated[float, Field(ge=0, le=MAX_TIME)]
Clearance = Annotated[float, Field(ge=0, le=MAX_CLEARANCE)]
Scale = Annotated[float, Field(gt=0, le=MAX_SCALE)]
Step = Annotated[float, Field(gt=0, le=MAX_ANGLE)]
StepDeg = Annotated[float, Field(gt=0, le=MAX_ANGLE_DEG)]
ConeAngle = Annotated[float, Field(ge=0, le=1.5707963267948966)]      # at most 90 deg
ConeAngleDeg = Annotated[float, Field(ge=0, le=90.0)]
NonNegStep = Annotated[float, Field(ge=0, le=MAX_ANGLE)]
NonNegStepDeg = Annotated[float, Field(ge=0, le=MAX_ANGLE_DEG)]
Name = Annotated[str, Field(min_length=1, max_length=MAX_NAME, pattern=r"^[A-Za-z0-9_.\-]+$")]


class _Strict(BaseModel):
    # strict: a boolean or a string is not a number ("0.02" and true are refused); finite numbers
    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)


def _one_of(obj, a: str, b: str, *, required: bool = False):
    va, vb = getattr(obj, a), getattr(obj, b)
    if va is not None and vb is not None:
        raise ValueError(f"give either '{a}' or '{b}', not both")
    if required and va is None and vb is None:
        raise ValueError(f"one of '{a}' or '{b}' is required")


class PoseFile(_Strict):
    """A pose: translation `xyz` (m) and one rotation form (default identity).

    rpy / rpy_deg: roll-pitch-yaw about the fixed x, y, z axes (R = Rz(yaw) Ry(pitch) Rx(roll));
    quat_wxyz: unit quaternion (w, x, y, z).
    """
    xyz: Vec3 = Field(default_factory=lambda: [0.0, 0.0, 0.0], description="translation, m")
    rpy: Rot3 | None = Field(None, description="roll, pitch, yaw about fixed x, y, z, rad")
    rpy_deg: Rot3Deg | None = Field(None, description="roll, pitch, yaw about fixed x, y, z, degrees")
    quat_wxyz: Vec4 | None = Field(None, description="unit quaternion w, x, y, z")

    @model_validator(mode="after")
    def _check(self):
        given = [k for k in ("rpy", "rpy_deg", "quat_wxyz") if getattr(self, k) is not None]
        if len(given) > 1:
            raise ValueError(f"give one rotation form, not {' and '.join(given)}")
        if self.quat_wxyz is not None and sum(v * v for v in self.quat_wxyz) < 1e-12:
            raise ValueError("quat_wxyz is the zero quaternion, which is no rotation; give a unit "
                             "quaternion w, x, y, z (identity: [1, 0, 0, 0])")
        return self


class _ShapeBase(_Strict):
    name: Name | None = Field(None, description="shape name (default: generated)")
    pose: PoseFile = Field(default_factory=PoseFile, description="pose in the owner frame")
    role: Literal["part", "fixture", "clamp", "floor", "obstacle"] = "obstacle"


class BoxFile(_ShapeBase):
    kind: Literal["box"]
    size: Annotated[list[Length], Field(min_length=3, max_length=3)] = Field(
        description="full lengths x, y, z in m, centred on the pose")


class CylinderFile(_ShapeBase):
    kind: Literal["cylinder", "capsule"]
    radius: Length = Field(description="m")
    length: Length = Field(description="m, along the local z axis, centred on the pose")


class SphereFile(_ShapeBase):
    kind: Literal["sphere"]
    radius: Length = Field(description="m")


class MeshFile(_ShapeBase):
    kind: Literal["mesh"]
    file: str = Field(description="STL, OBJ or GLB file, relative to the station file")
    scale: Scale = Field(1.0, description="factor applied to the mesh vertices (0.001 for mm)")


ShapeFile = Annotated[Union[BoxFile, CylinderFile, SphereFile, MeshFile], Field(discriminator="kind")]


class ToolFile(_Strict):
    """A tool on the robot flange: TCP offset and collision shapes (both in the flange frame)."""
    tcp: PoseFile = Field(default_factory=PoseFile, description="TCP pose in the flange frame")
    shapes: list[ShapeFile] = Field(default_factory=list, description="collision shapes, flange frame")


class RobotFile(_Strict):
    """One robot. Joint limits, speeds and accelerations default to the catalog values; a value
    given here must lie within the catalog's (tighter limits are fine)."""
    name: Name
    model: str = Field(description="catalog name (see `robocell robots`) or a URDF file path")
    base: PoseFile = Field(default_factory=PoseFile, description="base pose in the world frame")
    tool: Union[str, ToolFile, None] = Field(
        None, description="name of an entry in `tools`, or an inline tool; none = bare flange")
    q_min: Vec6 | None = Field(None, description="rad")
    q_min_deg: Vec6Deg | None = None
    q_max: Vec6 | None = Field(None, description="rad")
    q_max_deg: Vec6Deg | None = None
    qd_max: Vec6 | None = Field(None, description="rad/s")
    qd_max_deg: Vec6Deg | None = None
    qdd_max: Vec6 | None = Field(None, description="rad/s^2")
    qdd_max_deg: Vec6Deg | None = None
    home: Vec6 | None = Field(None, description="home configuration, rad (default: catalog home)")
    home_deg: Vec6Deg | None = None

    @model_validator(mode="after")
    def _check(self):
        for k in ("q_min", "q_max", "qd_max", "qdd_max", "home"):
            _one_of(self, k, k + "_deg")
        return self


ProcessTime = Union[Time, dict[str, Time]]


class TaskFile(_Strict):
    """One task. The frame is `frame` (a full pose; its z axis is the approach direction) or
    `position` + `approach` (tool pointing direction, into the surface) or `position` + `normal`
    (outward surface normal; approach = -normal). For inspection tasks give `feature` (the point
    looked at) instead of `position`: the camera TCP is placed `standoff` metres back along the
    view direction."""
    name: Name
    kind: Literal["weld", "seal", "inspect"] = "weld"
    position: Vec3 | None = Field(None, description="TCP position, m (world)")
    feature: Vec3 | None = Field(None, description="inspection: feature point looked at, m (world)")
    approach: Dir3 | None = Field(None, description="tool approach direction (into the surface)")
    normal: Dir3 | None = Field(None, description="outward surface normal (approach = -normal)")
    x_axis: Dir3 | None = Field(
        None, description="reference for the task x axis (projected onto the plane normal to the "
                          "approach; default world x, or world y when the approach is nearly x)")
    frame: PoseFile | None = Field(None, description="full task frame (z = approach)")
    rot_range: Range2 | None = Field(None, description="rotation about the tool z axis, rad [lo, hi]")
    rot_range_deg: Range2Deg | None = None
    rot_step: Step | None = Field(None, description="rad")
    rot_step_deg: StepDeg | None = None
    process_time: ProcessTime | None = Field(
        None, description="s; a number, or robot name -> s with '*' for any other robot")
    allowed_robots: Annotated[list[Name], Field(min_length=1)] | None = Field(
        None, description="default: every robot")
    group: str | None = None
    standoff: NonNegLength = Field(0.0, description="inspection: camera distance to the feature, m")
    cone_angle: ConeAngle | None = Field(None, description="inspection: view cone half-angle, rad")
    cone_angle_deg: ConeAngleDeg | None = None
    cone_step: NonNegStep | None = Field(None, description="inspection: tilt sampling step, rad")
    cone_step_deg: NonNegStepDeg | None = None

    @model_validator(mode="after")
    def _check(self):
        for k in ("rot_range", "rot_step", "cone_angle", "cone_step"):
            _one_of(self, k, k + "_deg")
        _one_of(self, "approach", "normal")
        if self.frame is not None:
            for k in ("position", "feature", "approach", "normal", "x_axis"):
                if getattr(self, k) is not None:
                    raise ValueError(f"give either 'frame' or '{k}', not both")
            if self.kind == "inspect" and self.standoff > 0:
                raise ValueError("an inspection task with a standoff takes 'feature' + 'approach', "
                                 "not 'frame'")
        else:
            # kind may also come from task_defaults: the builder checks 'feature' vs kind
            _one_of(self, "feature", "position")
            if self.position is None and self.feature is None:
                raise ValueError("'position' (or 'frame'; 'feature' for inspection) is required")
            if self.approach is None and self.normal is None:
                raise ValueError("'approach' or 'normal' (or 'frame') is required")
        return self


class TaskDefaults(_Strict):
    """Values applied to every task of a CSV file (and to inline tasks that omit them)."""
    kind: Literal["weld", "seal", "inspect"] | None = None
    rot_range: Range2 | None = None
    rot_range_deg: Range2Deg | None = None
    rot_step: Step | None = None
    rot_step_deg: StepDeg | None = None
    process_time: ProcessTime | None = None
    allowed_robots: Annotated[list[Name], Field(min_length=1)] | None = None
    group: str | None = None
    standoff: NonNegLength | None = None
    cone_angle: ConeAngle | None = None
    cone_angle_deg: ConeAngleDeg | None = None
    cone_step: NonNegStep | None = None
    cone_step_deg: NonNegStepDeg | None = None

    @model_validator(mode="after")
    def _check(self):
        for k in ("rot_range", "rot_step", "cone_angle", "cone_step"):
            _one_of(self, k, k + "_deg")
        return self


class TaskCsvFile(_Strict):
    """A CSV task list: lines `name,x,y,z,nx,ny,nz[,process_time]` (a header line starting with
    `name` and lines starting with `#` are skipped)."""
    file: str = Field(description="CSV file, relative to the station file")
    vector: Literal["approach", "normal"] = Field(
        "approach", description="meaning of nx,ny,nz: tool approach direction, or outward surface "
                                "normal (approach = -normal)")
    scale: Scale = Field(1.0, description="factor applied to x,y,z (0.001 for mm)")
    defaults: TaskDefaults = Field(default_factory=TaskDefaults)


class PrecedenceFile(_Strict):
    before: Name
    after: Name
    same_robot: bool | None = Field(None, description="true: same robot; false: different; null: either")


class RequirementsFile(_Strict):
    clearance_robot_robot: Clearance = Field(0.02, description="m")
    clearance_robot_env: Clearance = Field(0.01, description="m")
    sync_stop_time: NonNegTime = Field(0.15, description="s, stop + restart of a waiting robot")
    sync_comm_time: NonNegTime = Field(0.05, description="s, PLC communication per sync point")


class StationFile(_Strict):
    """A robot station: robots with tools, the static environment, the tasks and requirements."""
    name: Name
    description: str = ""
    tools: dict[Name, ToolFile] = Field(default_factory=dict, description="named tools")
    robots: list[RobotFile] = Field(min_length=1)
    environment: list[ShapeFile] = Field(default_factory=list)
    task_defaults: TaskDefaults = Field(default_factory=TaskDefaults,
                                        description="defaults for the inline tasks")
    tasks: list[TaskFile] = Field(default_factory=list)
    task_files: list[TaskCsvFile] = Field(default_factory=list, description="CSV task lists")
    precedences: list[PrecedenceFile] = Field(default_factory=list)
    requirements: RequirementsFile = Field(default_factory=RequirementsFile)


def json_schema() -> dict:
    """The JSON Schema of the station file (draft 2020-12), as shipped in the package."""
    schema = StationFile.model_json_schema()
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["title"] = "robocell station"
    return schema


def schema_text() -> str:
    return json.dumps(json_schema(), indent=2, sort_keys=True) + "\n"


if __name__ == "__main__":  # python -m robocell.station.schema: rewrite the shipped schema
    SCHEMA_PATH.write_text(schema_text())
    print(f"wrote {SCHEMA_PATH}")
