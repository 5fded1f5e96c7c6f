"""The URDF joint chains of the ROS-Industrial support packages, as tabulated in
`../shared/data/robot_kinematics_opw/urdf_joints.csv` (one row per `<joint>`).

Used to build the catalog (joint limits, maximum speeds) and to check the OPW forward kinematics
against the manufacturer-zero joint chain of the URDF (tests, `build_catalog`).

URDF conventions: a joint's `origin xyz rpy` places the joint frame in its parent link frame
(rpy = fixed-axis roll, pitch, yaw: R = Rz(yaw) Ry(pitch) Rx(roll)); the joint rotates its child
about `axis` (a unit vector in the joint frame) by q. Units m and rad.
"""
from __future__ import annotations

import csv
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from robocell.errors import StationError


@dataclass(frozen=True)
class UrdfJoint:
    name: str
    type: str
    xyz: np.ndarray          # (3,) m
    rpy: np.ndarray          # (3,) rad
    axis: np.ndarray         # (3,)
    lower: float | None      # rad
    upper: float | None      # rad
    velocity: float | None   # rad/s
    source: str              # "repo@commit path"
    status: str              # "merged branch" / "unmerged pull request"


def default_data_dir() -> Path | None:
    """`$ROBOCELL_DATA/robot_kinematics_opw` or `<repo>/../shared/data/robot_kinematics_opw`.

    Returns None when neither exists (the package itself does not need these tables).
    """
    candidates = []
    if os.environ.get("ROBOCELL_DATA"):
        candidates.append(Path(os.environ["ROBOCELL_DATA"]) / "robot_kinematics_opw")
    repo = Path(__file__).resolve().parents[3]
    candidates.append(repo.parent / "shared" / "data" / "robot_kinematics_opw")
    for c in candidates:
        if (c / "urdf_joints.csv").is_file():
            return c
    return None


def _floats(text: str, path, line: int, key: str) -> np.ndarray:
    try:
        return np.array([float(v) for v in text.split()], dtype=float)
    except ValueError:
        raise StationError("not a list of numbers", file=str(path), key=f"line {line}: {key}",
                           value=text, fix="write space-separated numbers") from None


def _opt_float(text: str) -> float | None:
    text = text.strip()
    return float(text) if text else None


def load_urdf_joints(path: str | os.PathLike | None = None) -> dict[str, list[UrdfJoint]]:
    """model name -> its joints in file order (only the first source file of a model is kept).

    Joints whose origin contains an unevaluated expression (e.g. `${radians(90)}`, only on passive
    piston joints) are skipped.
    """
    if path is None:
        d = default_data_dir()
        if d is None:
            raise StationError("URDF joint table not found", key="ROBOCELL_DATA",
                               fix="set ROBOCELL_DATA to the folder holding robot_kinematics_opw/")
        path = d / "urdf_joints.csv"
    out: dict[str, list[UrdfJoint]] = {}
    first_path: dict[str, str] = {}
    with open(path, newline="") as f:
        for line, row in enumerate(csv.DictReader(f), start=2):
            if "$" in row["origin_xyz"] + row["origin_rpy"]:
                continue
            model = row["model"]
            src = f"{row['repo']}@{row['commit']} {row['path']}"
            if first_path.setdefault(model, row["path"]) != row["path"]:
                continue
            joints = out.setdefault(model, [])
            if any(j.name == row["joint"] for j in joints):
                continue          # the same file listed twice
            axis = _floats(row["axis"], path, line, "axis")
            joints.append(UrdfJoint(
                name=row["joint"], type=row["type"],
                xyz=_floats(row["origin_xyz"], path, line, "origin_xyz"),
                rpy=_floats(row["origin_rpy"], path, line, "origin_rpy"),
                axis=axis / np.linalg.norm(axis),
                lower=_opt_float(row["lower_rad"]), upper=_opt_float(row["upper_rad"]),
                velocity=_opt_float(row["velocity_rad_s"]), source=src, status=row["status"]))
    return out


def arm_joints(joints: list[UrdfJoint]) -> list[UrdfJoint]:
    """The six actuated arm joints (joint_1..6 / joint_a1..a6), in chain order."""
    names = [f"joint_{i}" for i in range(1, 7)]
    alt = [f"joint_a{i}" for i in range(1, 7)]
    by_name = {j.name: j for j in joints}
    for cand in (names, alt):
        if all(n in by_name for n in cand):
            return [by_name[n] for n in cand]
    raise KeyError("no joint_1..6 / joint_a1..a6 chain")


def rpy_matrix(rpy) -> np.ndarray:
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def axis_angle_matrix(axis, angle: float) -> np.ndarray:
    x, y, z = axis
    c, s = np.cos(angle), np.sin(angle)
    C = 1 - c
    return np.array([[c + x * x * C, x * y * C - z * s, x * z * C + y * s],
                     [y * x * C + z * s, c + y * y * C, y * z * C - x * s],
                     [z * x * C - y * s, z * y * C + x * s, c + z * z * C]])


def chain_fk(joints: list[UrdfJoint], q) -> np.ndarray:
    """(4, 4) pose of the last joint's child link frame in the first joint's parent frame."""
    T = np.eye(4)
    for j, qj in zip(joints, q):
        M = np.eye(4)
        M[:3, :3] = rpy_matrix(j.rpy)
        M[:3, 3] = j.xyz
        R = np.eye(4)
        R[:3, :3] = axis_angle_matrix(j.axis, qj)
        T = T @ M @ R
    return T
