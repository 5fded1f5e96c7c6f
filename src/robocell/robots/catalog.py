"""The catalog of real six-axis industrial robots (`catalog.csv` in this package).

Each row holds published OPW parameters (m), joint offsets and sign corrections, joint limits and
maximum joint speeds from the manufacturer's ROS-Industrial URDF, and the source of each fact
(`repo@commit path`). Maximum accelerations are not published: the catalog uses the rule
`qdd_max = qd_max / 0.5 s` (full speed in half a second), a conservative choice for arms of this
class. The file stores degrees; `RobotSpec` holds radians. docs/robots.md lists the robots.

Joint values follow the manufacturer's zero and directions (the URDF joint values); see
`robocell.kinematics.opw` for the OPW convention.
"""
from __future__ import annotations

import csv
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from robocell.errors import StationError
from robocell.kinematics.opw import OPWParameters

CATALOG_PATH = Path(__file__).with_name("catalog.csv")


@dataclass(frozen=True, eq=False)
class RobotSpec:
    """One catalog robot. Angles rad, speeds rad/s, accelerations rad/s^2, lengths m."""
    name: str
    vendor: str
    label: str
    opw: OPWParameters
    q_min: np.ndarray
    q_max: np.ndarray
    qd_max: np.ndarray
    qdd_max: np.ndarray
    q_home: np.ndarray
    source: str           # "opw: repo@commit path; limits: repo@commit path"
    status: str           # status of the OPW source (merged branch / pull request / derived ...)
    fk_check: str         # result of the FK check against the URDF joint chain

    @property
    def reach(self) -> float:
        return self.opw.reach


def _vec(text: str, name: str, line: int, key: str, n: int = 6) -> np.ndarray:
    try:
        v = np.array([float(x) for x in text.split()], float)
    except ValueError:
        v = np.array([])
    if v.shape != (n,):
        raise StationError(f"robot {name!r}: expected {n} numbers", file=str(CATALOG_PATH),
                           key=f"line {line}: {key}", value=text,
                           fix="regenerate with python -m robocell.robots.build_catalog")
    return v


def _spec_from_row(r: dict, line: int) -> RobotSpec:
    from robocell.robots.build_catalog import home_configuration
    name = r["name"]
    try:
        geo = [float(r[k]) for k in ("a1", "a2", "b", "c1", "c2", "c3", "c4")]
    except (TypeError, ValueError):
        raise StationError(f"robot {name!r}: bad OPW parameter", file=str(CATALOG_PATH),
                           key=f"line {line}", value=r, fix="a1..c4 must be numbers (m)") from None
    offsets = np.radians(_vec(r["offsets_deg"], name, line, "offsets_deg"))
    signs = _vec(r["signs"], name, line, "signs")
    p = OPWParameters(*geo, offsets=tuple(float(x) for x in offsets),
                      signs=tuple(int(s) for s in signs))
    q_min = np.radians(_vec(r["q_min_deg"], name, line, "q_min_deg"))
    q_max = np.radians(_vec(r["q_max_deg"], name, line, "q_max_deg"))
    for a in (q_min, q_max):
        a.setflags(write=False)
    qd = np.radians(_vec(r["qd_max_deg_s"], name, line, "qd_max_deg_s"))
    qdd = np.radians(_vec(r["qdd_max_deg_s2"], name, line, "qdd_max_deg_s2"))
    home = home_configuration(p, q_min, q_max)
    for a in (qd, qdd, home):
        a.setflags(write=False)
    return RobotSpec(name=name, vendor=r["vendor"], label=r["label"], opw=p, q_min=q_min,
                     q_max=q_max, qd_max=qd, qdd_max=qdd, q_home=home,
                     source=f"opw: {r['opw_source']}; limits: {r['limits_source']}",
                     status=r["status"], fk_check=r["fk_check"])


@lru_cache(maxsize=1)
def _load() -> dict[str, RobotSpec]:
    out = {}
    with open(CATALOG_PATH, newline="") as f:
        lines = [ln for ln in f if not ln.startswith("#")]
    for i, r in enumerate(csv.DictReader(lines), start=4):
        out[r["name"]] = _spec_from_row(r, i)
    return out


def load_catalog() -> dict[str, RobotSpec]:
    """name -> RobotSpec for every catalog robot (a fresh dict; the specs are shared, frozen)."""
    return dict(_load())


def robot_names() -> list[str]:
    return list(_load())


def get_spec(name: str) -> RobotSpec:
    """The catalog robot `name`; StationError listing the known names if there is none."""
    specs = _load()
    if name not in specs:
        import difflib
        close = difflib.get_close_matches(name, specs, n=3)
        hint = f"did you mean {', '.join(close)}? " if close else ""
        raise StationError("unknown robot model", key="model", value=name,
                           fix=f"{hint}choose one of: {', '.join(specs)} (or a URDF path)")
    return specs[name]


def default_setup(model: str, name: str | None = None, T_world_base=None, tool=None):
    """A `RobotSetup` for catalog robot `model` with the catalog limits, speeds and home
    (handy for tests and notebooks; stations normally come from `robocell.station`)."""
    from robocell.station.model import RobotSetup, Tool
    spec = get_spec(model)
    T = np.eye(4) if T_world_base is None else np.asarray(T_world_base, float)
    tool = tool if tool is not None else Tool(name="flange", T_flange_tcp=np.eye(4))
    return RobotSetup(name=name or model, model=model, T_world_base=T, tool=tool,
                      q_min=spec.q_min.copy(), q_max=spec.q_max.copy(), qd_max=spec.qd_max.copy(),
                      qdd_max=spec.qdd_max.copy(), q_home=spec.q_home.copy())
