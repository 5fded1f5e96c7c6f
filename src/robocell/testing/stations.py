"""A generator of realistic, deterministic stud/spot welding stations (issue 20).

`generate_station(num_robots, num_tasks, seed)` returns a station *document*: the dict a station
YAML file parses to (see docs/station.md), validated like a file by `validate_document`.
`write_station(doc, path)` writes it as YAML (atomically: temp file + rename).

The cell (world frame: floor z = 0, x along the body, y to the left):

- a body-in-white-like part of boxes: floor panel, sills, tunnel, cross members, dash and rear
  panel, pillars with roof rails (the side frames), optionally a roof segment, and a door lying on
  a door fixture behind the body; the body length grows with the number of robots;
- fixture posts under the floor panel, clamps on the sills and roof rails, pedestals under the
  smaller robots, a few cable-boom columns behind the robots;
- 2-10 robots of mixed makers from the catalog, spaced along both sides of the body (rotated
  bases, some on pedestals); with an odd count one robot stands behind the door fixture;
- three tools: a straight stud gun, a stud gun with an offset and tilted TCP, a spot gun with an
  offset TCP; spot welds are allowed only for spot-gun robots (`allowed_robots`);
- tasks (T001, ...) on the part surfaces with their outward normals, some tilted 5-20 deg; process
  times by stud/spot class, some per robot; precedences with `same_robot` true, false and omitted.

Reach is estimated while generating (the wrist centre of the task frame, over the sampled
rotations about the tool axis, inside 0.92 of the arm's shell, the task within 0.85 x reach of
the base, and side faces approached from the robot's side); a task no robot is estimated to reach
is not emitted. Homes are checked against the environment and each other on a coarse skeleton of
the arm (FK of the catalog's OPW parameters); some robots get a *blocking* home (arm stretched
over the part) when it is clear. `robocell check` gives the exact answer.
"""
from __future__ import annotations

import math
import re
import os
import tempfile
from pathlib import Path

import numpy as np

from robocell.errors import StationError

MIN_ROBOTS, MAX_ROBOTS = 2, 10
MAX_TASKS = 400

# catalog robots used (reach m in the comments); sources with guessed offsets are left out
LARGE = ["kuka_kr150_r3100_2", "kuka_kr210_r3100_2", "abb_irb6640_185_280",
         "abb_irb6700_200_260", "kuka_kr270_r2700"]  # 2.8-3.4 (abb_irb4600_40_255: reached
#                                                 nothing in generated cells, left out)
MEDIUM = ["fanuc_m20ia10l", "kuka_kr16_r2010_2", "fanuc_m20ib25",
          "kuka_kr20_r1810_2", "fanuc_m20ia"]                                  # 1.9-2.3
SMALL = ["abb_irb2400", "fanuc_m16ib20", "kuka_kr16_r1610_2", "fanuc_m10ia7l"]  # 1.7-1.8

TOOLS = {
    # straight stud gun: TCP 0.38 m out of the flange (as the built-in stud-welding-4r)
    "stud_gun": {
        "tcp": {"xyz": [0.0, 0.0, 0.38]},
        "shapes": [
            {"name": "gun_body", "kind": "cylinder", "radius": 0.05, "length": 0.22,
             "pose": {"xyz": [0.0, 0.0, 0.16]}},
            {"name": "feeder", "kind": "box", "size": [0.08, 0.06, 0.10],
             "pose": {"xyz": [0.08, 0.0, 0.12]}},
        ],
    },
    # angled stud gun: TCP offset 0.10 m sideways and tilted 25 deg about the flange y axis
    "stud_gun_angled": {
        "tcp": {"xyz": [0.10, 0.0, 0.34], "rpy_deg": [0, 25, 0]},
        "shapes": [
            {"name": "gun_body", "kind": "cylinder", "radius": 0.045, "length": 0.20,
             "pose": {"xyz": [0.0, 0.0, 0.145]}},
        ],
    },
    # spot (C-)gun: transformer on the flange, electrode arm offset 0.08 m, TCP 0.42 m out,
    # tilted 10 deg about the flange x axis
    "spot_gun": {
        "tcp": {"xyz": [0.0, 0.08, 0.42], "rpy_deg": [-10, 0, 0]},
        "shapes": [
            {"name": "transformer", "kind": "cylinder", "radius": 0.06, "length": 0.14,
             "pose": {"xyz": [0.0, 0.0, 0.13]}},
            {"name": "arm", "kind": "cylinder", "radius": 0.03, "length": 0.10,
             "pose": {"xyz": [0.0, 0.07, 0.30]}},
        ],
    },
}

STUD_TIMES = (1.2, 1.5, 1.8, 2.2, 2.6)
SPOT_TIMES = (2.0, 2.4, 2.8, 3.2)

# paper (OPW) angles, deg: the same geometry for every maker (robocell.kinematics.opw)
HOME_TUCKED = [(0, -35, 115, 0, 100, 0), (0, -45, 125, 0, 100, 0), (0, -55, 140, 0, 90, 0),
               (0, -25, 100, 0, 110, 0)]
HOME_BLOCKING = [(0, 15, 75, 0, 95, 0), (0, 5, 80, 0, 100, 0), (0, 20, 85, 0, 80, 0),
                 (0, -5, 75, 0, 110, 0)]


# shapes a part lies on: the first centimetres of a task's line of approach are as close to
# them as to the part itself (the door, 4 cm thick, on its fixture)
RESTS_ON = {"door": ("door_fixture",)}


def _check_args(num_robots, num_tasks, seed, options):
    def bad(key, value, fix, msg="invalid value"):
        raise StationError(msg, key=key, value=value, fix=fix)

    if isinstance(num_robots, bool) or not isinstance(num_robots, (int, np.integer)) or \
            not MIN_ROBOTS <= num_robots <= MAX_ROBOTS:
        bad("--robots", num_robots, f"give {MIN_ROBOTS} to {MAX_ROBOTS} robots",
            "number of robots out of range")
    if isinstance(num_tasks, bool) or not isinstance(num_tasks, (int, np.integer)) or \
            not 1 <= num_tasks <= MAX_TASKS:
        bad("--tasks", num_tasks, f"give 1 to {MAX_TASKS} tasks", "number of tasks out of range")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        bad("--seed", seed, "give a non-negative integer seed")
    known = {"roof", "door", "blocking_homes", "precedence_fraction", "name"}
    for k in options:
        if k not in known:
            bad(k, k, "known options: " + ", ".join(sorted(known)), "unknown generator option")
    pf = options.get("precedence_fraction")
    if pf is not None and not (0.0 <= float(pf) <= 0.5):
        bad("precedence_fraction", pf, "give a fraction in [0, 0.5]")
    bh = options.get("blocking_homes")
    if bh is not None and not (isinstance(bh, (int, np.integer)) and 0 <= bh <= num_robots):
        bad("blocking_homes", bh, f"give 0 to {num_robots}")


# ----------------------------------------------------------------------------------------------
# small geometry helpers

def _r(x, nd=4):
    return [round(float(v), nd) + 0.0 for v in x]


def _box(name, center, size, role):
    return {"name": name, "kind": "box", "size": _r(size), "pose": {"xyz": _r(center)},
            "role": role}


def _rpy_matrix(rpy_deg):
    r, p, y = np.radians(rpy_deg)
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    return Rz @ Ry @ Rx


def _pose(pose: dict) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = _rpy_matrix(pose.get("rpy_deg", [0, 0, 0]))
    T[:3, 3] = pose.get("xyz", [0, 0, 0])
    return T


def _task_frame(p, approach) -> np.ndarray:
    """The loader's task frame: z = approach, x = world x (world y near x) projected."""
    z = np.asarray(approach, float) / np.linalg.norm(approach)
    ref = np.array([1.0, 0, 0]) if abs(z[0]) < math.cos(math.radians(25)) else np.array([0, 1.0, 0])
    x = ref - z * (ref @ z)
    x /= np.linalg.norm(x)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, np.cross(z, x), z, p
    return T


def _box_distance(pt, box) -> float:
    """Distance of point(s) (..., 3) to an axis-aligned box {center, half}; 0 inside."""
    d = np.abs(np.asarray(pt) - box["c"]) - box["h"]
    return np.linalg.norm(np.maximum(d, 0.0), axis=-1)


class _Geo:
    """The environment as axis-aligned boxes (name, role, c, h) for the generator's checks."""

    def __init__(self):
        self.shapes: list[dict] = []   # documents
        self.boxes: list[dict] = []

    def add(self, name, center, size, role, doc=None):
        self.shapes.append(doc or _box(name, center, size, role))
        self.boxes.append({"name": name, "role": role, "c": np.asarray(center, float),
                           "h": np.asarray(size, float) / 2})

    def _arrays(self):
        if getattr(self, "_n", -1) != len(self.boxes):
            self._n = len(self.boxes)
            self._C = np.array([b["c"] for b in self.boxes])
            self._H = np.array([b["h"] for b in self.boxes])
            self._index = {b["name"]: i for i, b in enumerate(self.boxes)}
        return self._C, self._H

    def clear(self, pts, margin, skip=()) -> bool:
        """True when every point is at least `margin` from every box but those in `skip`."""
        C, H = self._arrays()
        keep = np.ones(len(C), bool)
        for name in skip:
            i = self._index.get(name)
            if i is not None:
                keep[i] = False
        pts = np.atleast_2d(pts)
        mmax = float(np.max(margin))
        lo = pts.min(axis=0) - mmax
        hi = pts.max(axis=0) + mmax
        keep &= np.all(C + H > lo, axis=1) & np.all(C - H < hi, axis=1)  # bounding-box cull
        if not keep.any():
            return True
        d = np.abs(pts[:, None, :] - C[None, keep]) - H[None, keep]
        dist = np.linalg.norm(np.maximum(d, 0.0), axis=-1)
        margin = np.asarray(margin, float)
        if margin.ndim:
            margin = margin[:, None]
        return bool(np.all(dist >= margin))


# ----------------------------------------------------------------------------------------------
# robots: reach estimate and homes

class _Arm:
    def __init__(self, doc: dict, tool: dict):
        from robocell.robots.catalog import load_catalog
        from robocell.kinematics.opw import opw_chain
        spec = load_catalog()[doc["model"]]
        self.name, self.spec, self.p = doc["name"], spec, spec.opw
        self.reach = float(spec.reach)
        self.T_base = _pose(doc["base"])
        self.T_base_inv = np.linalg.inv(self.T_base)
        self.T_tcp = _pose(tool["tcp"])
        self.T_tcp_inv = np.linalg.inv(self.T_tcp)
        self.shell = self.p.c2 + math.hypot(self.p.a2, self.p.c3)
        self.chain = opw_chain(self.p)
        self.tool_name = doc["tool"]

    def reaches(self, p, approach, rot_deg=(-180, 180), rot_step=45, geo=None, host=None) -> bool:
        """Estimate: wrist centre in the shell for some sampled rotation, task within 0.85 x reach
        of the base, side faces approached from this robot's side, and (with `geo`) the straight
        lines shoulder -> wrist centre -> flange clear of the environment (but the host shape)."""
        b = self.T_base[:3, 3]
        if math.hypot(p[0] - b[0], p[1] - b[1]) > 0.85 * self.reach:
            return False
        a = np.asarray(approach, float)
        if abs(a[2]) < 0.7:  # a side face: the normal (-a) must face the robot
            to_base = b[:2] - np.asarray(p[:2])
            to_base /= max(np.linalg.norm(to_base), 1e-9)
            if float(-a[:2] @ to_base) / max(np.linalg.norm(a[:2]), 1e-9) < 0.2:
                return False
        T = _task_frame(p, a)
        lo, hi = rot_deg
        n = max(1, int(math.ceil((hi - lo) / rot_step)))
        angles = np.radians(np.linspace(lo, hi, n + 1)[:-1] if hi - lo >= 359.9 else
                            np.linspace(lo, hi, n + 1))
        c4 = self.p.c4
        for phi in angles:
            Rz = np.eye(4)
            Rz[:2, :2] = [[math.cos(phi), -math.sin(phi)], [math.sin(phi), math.cos(phi)]]
            F = T @ Rz @ self.T_tcp_inv
            wc = F[:3, 3] - c4 * F[:3, 2]
            wb = self.T_base_inv[:3, :3] @ wc + self.T_base_inv[:3, 3]
            rho = math.hypot(wb[0], wb[1])
            if rho < 0.3:
                continue
            d = math.hypot(rho - self.p.a1, wb[2] - self.p.c1)
            if not (0.35 * self.shell <= d <= 0.88 * self.shell and F[2, 3] > 0.15):
                continue
            if geo is None or self._arm_clear(wb, rho, wc, F, geo, host):
                return True
        return False

    def _arm_clear(self, wb, rho, wc, F, geo, host) -> bool:
        """An elbow-up (else elbow-down) arm in the plane of the wrist centre: shoulder -> elbow
        -> wrist centre -> flange -> most of the tool, as thick segments, clear of `geo`."""
        from robocell.kinematics.capsules import RADIUS_FACTORS
        p, R = self.p, self.reach
        L3 = math.hypot(p.a2, p.c3)
        S = np.array([p.a1, p.c1])
        Wp = np.array([rho, wb[2]])
        dv = Wp - S
        d = float(np.linalg.norm(dv))
        cos_a = (p.c2 ** 2 + d ** 2 - L3 ** 2) / (2 * p.c2 * d)
        if abs(cos_a) > 1:
            return False
        alpha = math.acos(cos_a)
        u = np.array([wb[0] / rho, wb[1] / rho])
        Rb, tb = self.T_base[:3, :3], self.T_base[:3, 3]

        def world(rz):
            return Rb @ np.array([rz[0] * u[0], rz[0] * u[1], rz[1]]) + tb

        t = np.linspace(0.0, 1.0, 10)[:, None]
        sh = world(S)
        tool_end = F[:3, 3] + 0.6 * (self._tcp_point(F) - F[:3, 3])
        skip = (f"pedestal_{self.name}", "floor")
        if not geo.clear(wc + t * (F[:3, 3] - wc), RADIUS_FACTORS[5] * R, skip=skip):
            return False
        if not geo.clear(F[:3, 3] + t * (tool_end - F[:3, 3]), 0.05, skip=skip + (host,)):
            return False
        for sgn in (1, -1):
            a = sgn * alpha
            e_dir = np.array([dv[0] * math.cos(a) - dv[1] * math.sin(a),
                              dv[0] * math.sin(a) + dv[1] * math.cos(a)]) / d
            E = S + p.c2 * e_dir
            th2 = math.atan2(e_dir[0], e_dir[1])
            th3 = math.atan2(Wp[0] - E[0], Wp[1] - E[1]) - th2 - math.atan2(p.a2, p.c3)
            q = self.p.q_of_paper([math.atan2(wb[1], wb[0]), th2, th3, 0, 0, 0])
            q = (q + np.pi) % (2 * np.pi) - np.pi
            if np.any(q[:3] < self.spec.q_min[:3]) or np.any(q[:3] > self.spec.q_max[:3]):
                continue
            el = world(E)
            if geo.clear(sh + t * (el - sh), RADIUS_FACTORS[2] * R, skip=skip) and \
                    geo.clear(el + t * (wc - el), RADIUS_FACTORS[4] * R, skip=skip):
                return True
        return False

    def _tcp_point(self, F) -> np.ndarray:
        return (F @ self.T_tcp)[:3, 3]

    def skeleton(self, q) -> tuple[np.ndarray, np.ndarray]:
        """Points (k, 3) along the arm and tool in the world, with radii (k,)."""
        from robocell.kinematics.opw import chain_poses
        from robocell.kinematics.capsules import RADIUS_FACTORS
        M, axes, T6f = self.chain
        fr = chain_poses(M, axes, q)
        flange = fr[5] @ T6f
        tcp = flange @ self.T_tcp
        R = self.reach
        segs = [(fr[1][:3, 3], fr[2][:3, 3], RADIUS_FACTORS[2] * R),
                (fr[2][:3, 3], fr[3][:3, 3], RADIUS_FACTORS[3] * R),
                (fr[3][:3, 3], fr[4][:3, 3], RADIUS_FACTORS[4] * R),
                (fr[4][:3, 3], flange[:3, 3], RADIUS_FACTORS[5] * R),
                (flange[:3, 3], tcp[:3, 3], 0.07)]
        pts, rad = [], []
        for a, b, r in segs:
            k = max(2, int(np.linalg.norm(b - a) / 0.05) + 1)
            for t in np.linspace(0, 1, k):
                pts.append(a + t * (b - a))
                rad.append(r)
        pts = np.array(pts) @ self.T_base[:3, :3].T + self.T_base[:3, 3]
        return pts, np.array(rad)

    def q_of_paper(self, theta_deg) -> np.ndarray:
        q = self.p.q_of_paper(np.radians(theta_deg))
        q = (q + np.pi) % (2 * np.pi) - np.pi
        return np.clip(q, self.spec.q_min + 1e-3, self.spec.q_max - 1e-3)


def _home_clear(arm, q, geo, placed, margin=0.06) -> bool:
    pts, rad = arm.skeleton(q)
    if not geo.clear(pts, rad + margin, skip=(f"pedestal_{arm.name}",)):
        return False
    for opts, orad in placed:
        d = np.linalg.norm(pts[:, None, :] - opts[None, :, :], axis=-1)
        if np.any(d < rad[:, None] + orad[None, :] + 0.08):
            return False
    return True


# ----------------------------------------------------------------------------------------------
# the generator

def generate_station(num_robots: int, num_tasks: int, seed: int, **options) -> dict:
    """A station document with `num_robots` robots (2-10) and `num_tasks` tasks (1-400).

    Deterministic given the arguments. Options: `roof` (bool; default: by the seed), `door`
    (bool; default: with an odd robot count or by the seed), `blocking_homes` (how many robots get
    a home stretched over the part; default: by the seed, 0-2), `precedence_fraction` (precedences
    per task, default 0.06), `name` (default `gen-{robots}r-{tasks}t-s{seed}`), `certify`
    (default True: the draft's cheap reach estimate is checked with robocell's own task planner,
    see certify_station).
    """
    certify = options.pop("certify", True)
    _check_args(num_robots, num_tasks, seed, options)
    if not certify:
        doc = _draft_station(num_robots, num_tasks, seed, **options)
        doc.pop("_home_candidates")
        return doc
    options.setdefault("name", f"gen-{int(num_robots)}r-{int(num_tasks)}t-s{int(seed)}")
    extra = max(2, num_tasks // 4)
    for _ in range(4):
        doc = certify_station(_draft_station(num_robots, num_tasks + extra, seed, **options),
                              num_tasks)
        if doc is not None and not doc.pop("_idle_robots"):
            return doc
        if doc is not None:
            # a robot the draft's estimate gave tasks that the task planner refused: draft
            # again, keeping every task within reach of some base for the planner to decide
            lenient = certify_station(_draft_station(num_robots, num_tasks + 2 * extra, seed,
                                                     _lenient=True, **options), num_tasks)
            if lenient is not None and not lenient.pop("_idle_robots"):
                return lenient
            return doc
        extra *= 2
    raise StationError("could not place enough tasks the robots reach", key="--tasks",
                       value=num_tasks, fix="ask for fewer tasks or more robots")


def certify_station(doc: dict, num_tasks: int) -> dict | None:
    """The draft `doc` (with more tasks than asked) made valid with robocell's own task planner
    and collision world (real kinematics, certified distances): the first `num_tasks` tasks that
    at least one robot can do (renumbered T001..), precedences whose tasks are kept and whose
    same_robot flag the task plan allows, and homes that keep every clearance (another candidate
    home of the draft otherwise). None when fewer than `num_tasks` tasks are reachable."""
    from robocell.geometry import CollisionWorld
    from robocell.kinematics import build_robot_model
    from robocell.station.io import station_from_dict
    from robocell.taskplan import plan_tasks
    from robocell.taskplan.plan import required_env_clearance
    candidates = doc.pop("_home_candidates")
    st = station_from_dict(doc)
    models = {r.name: build_robot_model(r) for r in st.robots}
    world = CollisionWorld(st, models)
    data = world.create_data()
    req = st.requirements
    env_c = required_env_clearance(req)
    homes = {}
    for rd, cands in zip(doc["robots"], candidates):       # homes: first clear candidate
        r = rd["name"]
        for deg in [rd["home_deg"]] + cands:
            q = np.radians(deg)
            if world.env_distance(r, q, data) < env_c or world.self_distance(r, q, data) < 0.005:
                continue
            if any(world.pair_distance(r, q, o, qo, data) < req.clearance_robot_robot + 0.01
                   for o, qo in homes.items()):
                continue
            rd["home_deg"] = [round(float(x), 1) + 0.0 for x in deg]
            break
        homes[r] = np.radians(rd["home_deg"])
    st = station_from_dict(doc)
    models = {r.name: build_robot_model(r) for r in st.robots}
    from robocell.progress import quiet
    with quiet():       # the generator's own check, not a stage of the user's run
        plan = plan_tasks(st, models, world=CollisionWorld(st, models), raise_unreachable=False)
    keep = [t for t in doc["tasks"] if plan.robots_for(t["name"])]
    if len(keep) < num_tasks:
        return None
    keep = keep[:num_tasks]
    rename = {t["name"]: f"T{i:03d}" for i, t in enumerate(keep, start=1)}
    reach = {rename[t["name"]]: set(plan.robots_for(t["name"])) for t in keep}
    for t in keep:
        t["name"] = rename[t["name"]]
    precs = []
    for p in doc.get("precedences", []):
        if p["before"] not in rename or p["after"] not in rename:
            continue
        a, b = rename[p["before"]], rename[p["after"]]
        flag = p.get("same_robot")
        if flag is True and not reach[a] & reach[b]:
            continue
        if flag is False and len(reach[a] | reach[b]) < 2:
            continue
        precs.append({**p, "before": a, "after": b})
    doc["tasks"] = keep
    doc.pop("precedences", None)
    if precs:
        doc["precedences"] = precs
    doc["description"] = re.sub(r"\d+ stud/spot welds", f"{num_tasks} stud/spot welds",
                                doc["description"])
    doc["_idle_robots"] = [r for r in st.robot_names
                           if not any(r in reach[t["name"]] for t in keep)]
    return doc


def _draft_station(num_robots: int, num_tasks: int, seed: int, **options) -> dict:
    """The generator's draft: geometry, robots, tools and `num_tasks` tasks placed with a cheap
    reach and collision estimate (generate_station certifies it)."""
    lenient = options.pop("_lenient", False)
    num_robots, num_tasks, seed = int(num_robots), int(num_tasks), int(seed)
    rng = np.random.default_rng(seed)
    name = options.get("name") or f"gen-{num_robots}r-{num_tasks}t-s{seed}"
    roof = options.get("roof")
    roof = bool(rng.random() < 0.5) if roof is None else bool(roof)
    n_end = num_robots % 2
    door = options.get("door")
    door = bool(n_end or rng.random() < 0.4) if door is None else bool(door)
    n_side = num_robots // 2

    # --- robot models and placement (x along the body, both sides)
    pool = LARGE + MEDIUM + SMALL
    weights = np.array([3.0] * len(LARGE) + [2.0] * len(MEDIUM) + [1.0] * len(SMALL))
    side_models = [pool[i] for i in rng.choice(len(pool), size=2 * n_side, p=weights / weights.sum())]
    # mixed makers: at least two vendors when there are two or more robots
    vendors = {m.split("_")[0] for m in side_models}
    if len(vendors) < 2:
        other = [m for m in pool if m.split("_")[0] not in vendors]
        side_models[-1] = other[int(rng.integers(len(other)))]
    from robocell.robots.catalog import load_catalog
    cat = load_catalog()
    reach = {m: float(cat[m].reach) for m in pool}

    W = 1.5                                     # body width over the sills
    z0 = round(float(rng.uniform(0.72, 0.86)), 3)  # floor panel top
    spacing = 1.25 + 0.12 * float(rng.random())
    L = max(2.8, n_side * spacing + 0.5)        # body length
    x_half = L / 2

    robots, pedestals = [], []
    k = 0
    for side, sgn in (("left", 1), ("right", -1)):
        stagger = float(rng.uniform(-0.15, 0.15))
        for i in range(n_side):
            model = side_models[k]
            k += 1
            R = reach[model]
            x = -(n_side - 1) * spacing / 2 + i * spacing + stagger
            y = sgn * (max(W / 2 + 0.6, 0.62 * R) + float(rng.uniform(-0.05, 0.08)))
            h = 0.0
            if R < 2.0:
                h = round(float(rng.uniform(0.35, 0.55)), 2)
            elif R < 2.5 and rng.random() < 0.5:
                h = round(float(rng.uniform(0.2, 0.35)), 2)
            yaw = -90 * sgn + float(rng.uniform(-15, 15))
            if rng.random() < 0.2:   # strongly rotated base, facing along the body
                yaw += float(rng.choice([-35, 35]))
            robots.append({"model": model, "xyz": [x, y, h], "yaw": yaw, "side": side})
    if n_end:
        model = MEDIUM[int(rng.integers(len(MEDIUM)))] if rng.random() < 0.6 else \
            SMALL[int(rng.integers(len(SMALL)))]
        R = reach[model]
        xd = -x_half - 0.75
        x = xd - 0.45 - max(0.75, 0.42 * R)
        h = round(float(rng.uniform(0.3, 0.5)), 2) if R < 2.5 else 0.0
        robots.append({"model": model, "xyz": [x, float(rng.uniform(-0.3, 0.3)), h],
                       "yaw": float(rng.uniform(-10, 10)), "side": "end"})

    # tools: at least one stud gun; spot guns on about a third of the robots
    tool_names = []
    for _ in robots:
        u = rng.random()
        tool_names.append("spot_gun" if u < 0.33 else "stud_gun_angled" if u < 0.55 else "stud_gun")
    if "stud_gun" not in tool_names and "stud_gun_angled" not in tool_names:
        tool_names[0] = "stud_gun"

    robot_docs = []
    for j, (rb, tool) in enumerate(zip(robots, tool_names), start=1):
        robot_docs.append({"name": f"R{j}", "model": rb["model"], "tool": tool,
                           "base": {"xyz": _r(rb["xyz"], 3), "rpy_deg": [0, 0, round(rb["yaw"], 1)]}})

    # --- environment
    geo = _Geo()
    floor_x = L + 2 * 3.0 + (3.0 if n_end else 0.0)
    floor_y = 2 * max(abs(r["xyz"][1]) for r in robots) + 2.5
    fx_center = -1.5 if n_end else 0.0
    geo.add("floor", [fx_center, 0, -0.015], [floor_x, floor_y, 0.02], "floor")
    for j, rb in enumerate(robots, start=1):
        h = rb["xyz"][2]
        if h > 0:
            geo.add(f"pedestal_R{j}", [rb["xyz"][0], rb["xyz"][1], (h - 0.005) / 2],
                    [0.7, 0.7, h - 0.005], "fixture")
    n_posts = max(2, int(round(L / 1.4)))
    for i, x in enumerate(np.linspace(-x_half + 0.4, x_half - 0.4, n_posts)):
        for sy, sname in ((1, "l"), (-1, "r")):
            geo.add(f"post{i + 1}{sname}", [x, sy * 0.45, (z0 - 0.02) / 2],
                    [0.15, 0.15, z0 - 0.02], "fixture")
    geo.add("floor_panel", [0, 0, z0 - 0.01], [L - 0.2, W - 0.2, 0.02], "part")
    for sy, side in ((1, "left"), (-1, "right")):
        geo.add(f"sill_{side}", [0, sy * (W / 2 - 0.07), z0 + 0.05], [L, 0.14, 0.20], "part")
    tunnel_len = L * 0.7
    geo.add("tunnel", [0.05, 0, z0 + 0.075], [tunnel_len, 0.25, 0.15], "part")
    n_cross = max(2, int(round(L / 1.3)))
    cross_x = np.linspace(-x_half + 0.7, x_half - 0.5, n_cross) + rng.uniform(-0.1, 0.1, n_cross)
    for i, x in enumerate(cross_x, start=1):
        geo.add(f"cross_member{i}", [x, 0, z0 + 0.04], [0.12, W - 0.2, 0.08], "part")
    geo.add("dash", [x_half - 0.05, 0, z0 + 0.21], [0.10, W - 0.2, 0.40], "part")
    geo.add("rear_panel", [-x_half + 0.05, 0, z0 + 0.16], [0.10, W - 0.2, 0.30], "part")
    # side frames: pillars on the sills; with a roof, roof rails over the cabin segment (two
    # adjacent pillars in the middle) carry a roof panel
    n_pillars = max(3, int(round(L / 1.3)) + 1)
    pillar_x = np.linspace(-x_half + 0.35, x_half - 0.45, n_pillars)
    z_rail = z0 + 0.95
    for sy, side in ((1, "left"), (-1, "right")):
        for i, x in enumerate(pillar_x, start=1):
            geo.add(f"pillar{i}_{side}", [x, sy * (W / 2 - 0.07), (z0 + 0.15 + z_rail) / 2],
                    [0.12, 0.10, z_rail - z0 - 0.15], "part")
    roof_span = None
    if roof:
        i = (n_pillars - 1) // 2
        roof_span = (pillar_x[i] - 0.06, pillar_x[min(i + 1, n_pillars - 1)] + 0.06)
        for sy, side in ((1, "left"), (-1, "right")):
            geo.add(f"roof_rail_{side}", [(roof_span[0] + roof_span[1]) / 2,
                                          sy * (W / 2 - 0.07), z_rail + 0.04],
                    [roof_span[1] - roof_span[0], 0.12, 0.08], "part")
        geo.add("roof", [(roof_span[0] + roof_span[1]) / 2, 0, z_rail + 0.09],
                [roof_span[1] - roof_span[0], W - 0.1, 0.02], "part")
    # clamps on the sills (between the pillars) and on the roof rails
    mids = (pillar_x[:-1] + pillar_x[1:]) / 2
    c = 0
    for sy, side in ((1, "left"), (-1, "right")):
        for x in mids:
            if rng.random() < 0.7:
                c += 1
                geo.add(f"clamp{c}", [x + float(rng.uniform(-0.15, 0.15)), sy * (W / 2 - 0.07),
                                      z0 + 0.21], [0.08, 0.10, 0.12], "clamp")
        if roof and rng.random() < 0.6:
            c += 1
            geo.add(f"clamp{c}", [(roof_span[0] + roof_span[1]) / 2, sy * (W / 2 - 0.07),
                                  z_rail + 0.13], [0.08, 0.10, 0.10], "clamp")
    if door:
        xd = -x_half - 0.75
        geo.add("door_fixture", [xd, 0, 0.43], [0.7, 0.9, 0.86], "fixture")
        geo.add("door", [xd, 0, 0.88], [0.85, 1.1, 0.04], "part")
        geo.add("door_clamp1", [xd + 0.3, 0.5, 0.95], [0.08, 0.08, 0.10], "clamp")
        geo.add("door_clamp2", [xd - 0.3, -0.5, 0.95], [0.08, 0.08, 0.10], "clamp")
    # cable-boom columns behind some robots
    for j, rb in enumerate(robots):
        if rb["side"] != "end" and rng.random() < 0.25:
            sy = 1 if rb["side"] == "left" else -1
            geo.add(f"column{j + 1}", [rb["xyz"][0] + 0.6, rb["xyz"][1] + sy * 0.9, 1.25],
                    [0.2, 0.2, 2.5], "obstacle",
                    doc={"name": f"column{j + 1}", "kind": "cylinder", "radius": 0.1,
                         "length": 2.5,
                         "pose": {"xyz": _r([rb["xyz"][0] + 0.6, rb["xyz"][1] + sy * 0.9, 1.25])},
                         "role": "obstacle"})

    arms = [_Arm(d, TOOLS[d["tool"]]) for d in robot_docs]

    # --- surfaces: (group, host, center, u half-vector, v half-vector, normal, weight, spot?)
    surf = []
    hw = W / 2
    surf.append(("floor", "floor_panel", [0, 0, z0], [L / 2 - 0.2, 0, 0], [0, hw - 0.2, 0],
                 [0, 0, 1], 6.0, 0.1))
    surf.append(("tunnel_top", "tunnel", [0.05, 0, z0 + 0.15], [tunnel_len / 2 - 0.1, 0, 0],
                 [0, 0.08, 0], [0, 0, 1], 1.5, 0.0))
    for sy, side in ((1, "left"), (-1, "right")):
        surf.append((f"tunnel_side_{side}", "tunnel", [0.05, sy * 0.125, z0 + 0.085],
                     [tunnel_len / 2 - 0.1, 0, 0], [0, 0, 0.03], [0, sy, 0], 0.6, 0.0))
        surf.append((f"sill_outer_{side}", f"sill_{side}", [0, sy * hw, z0 + 0.05],
                     [L / 2 - 0.1, 0, 0], [0, 0, 0.06], [0, sy, 0], 3.0, 0.6))
        surf.append((f"sill_top_{side}", f"sill_{side}", [0, sy * (hw - 0.07), z0 + 0.15],
                     [L / 2 - 0.1, 0, 0], [0, 0.04, 0], [0, 0, 1], 1.5, 0.6))
        for i, x in enumerate(pillar_x, start=1):
            surf.append((f"pillar_{side}", f"pillar{i}_{side}",
                         [x, sy * (hw - 0.02), (z0 + 0.15 + z_rail) / 2], [0.03, 0, 0],
                         [0, 0, (z_rail - z0 - 0.15) / 2 - 0.08], [0, sy, 0], 0.5, 0.7))
        if roof:
            surf.append((f"roof_rail_{side}", f"roof_rail_{side}",
                         [(roof_span[0] + roof_span[1]) / 2, sy * (hw - 0.01), z_rail + 0.04],
                         [(roof_span[1] - roof_span[0]) / 2 - 0.05, 0, 0], [0, 0, 0.02],
                         [0, sy, 0], 0.8, 0.7))
    for i, x in enumerate(cross_x, start=1):
        surf.append(("cross_member", f"cross_member{i}", [x, 0, z0 + 0.08], [0.03, 0, 0],
                     [0, hw - 0.2, 0], [0, 0, 1], 0.8, 0.0))
    surf.append(("dash", "dash", [x_half - 0.1, 0, z0 + 0.25], [0, 0, 0], [0, hw - 0.25, 0.1],
                 [-1, 0, 0], 0.8, 0.0))
    surf.append(("rear_panel", "rear_panel", [-x_half + 0.1, 0, z0 + 0.2], [0, 0, 0],
                 [0, hw - 0.25, 0.08], [1, 0, 0], 0.6, 0.0))
    if roof:
        surf.append(("roof", "roof", [(roof_span[0] + roof_span[1]) / 2, 0, z_rail + 0.1],
                     [(roof_span[1] - roof_span[0]) / 2 - 0.08, 0, 0], [0, hw - 0.15, 0],
                     [0, 0, 1], 1.5, 0.3))
    if door:
        surf.append(("door", "door", [-x_half - 0.75, 0, 0.9], [0.35, 0, 0], [0, 0.45, 0],
                     [0, 0, 1], 2.0 if n_end else 1.0, 0.3))
    w = np.array([s[6] for s in surf])
    w = w / w.sum()
    spot_robots = {a.name for a in arms if a.tool_name == "spot_gun"}

    tasks, cands, kinds = [], [], []
    positions = []
    attempts, spacing_min = 0, 0.06
    while len(tasks) < num_tasks:
        attempts += 1
        if attempts > 400 * num_tasks:
            raise StationError("could not place the tasks", key="--tasks", value=num_tasks,
                               fix="ask for fewer tasks")
        if attempts % (50 * num_tasks) == 0:
            spacing_min *= 0.7
        s = surf[int(rng.choice(len(surf), p=w))]
        group, host, center, u, v, normal, _, spot_p = s
        p = np.asarray(center, float) + rng.uniform(-1, 1) * np.asarray(u) + \
            rng.uniform(-1, 1) * np.asarray(v)
        nvec = np.asarray(normal, float)
        if rng.random() < 0.3:  # curved panels: tilt the normal 5-20 deg
            t = np.radians(rng.uniform(5, 20))
            axis = np.cross(nvec, rng.normal(size=3))
            axis /= np.linalg.norm(axis)
            nvec = nvec * math.cos(t) + np.cross(axis, nvec) * math.sin(t)
        # free line of approach: the tool axis 0.02-0.55 m above the surface is clear
        line = p[None, :] + np.linspace(0.02, 0.55, 12)[:, None] * nvec[None, :]
        if not geo.clear(line, 0.07, skip=(host,) + RESTS_ON.get(host, ())):
            continue
        if not geo.clear(line[2:], 0.05):
            continue
        if positions and np.min(np.linalg.norm(np.array(positions) - p, axis=1)) < spacing_min:
            continue
        spot = bool(spot_robots) and rng.random() < spot_p
        rot = (-90, 90) if spot else (-180, 180)
        step = 30 if spot else 45
        who = [a.name for a in arms if a.reaches(p, -nvec, rot, step, geo, host)]
        if lenient and not who:    # let the task planner decide (certify_station)
            who = [a.name for a in arms if a.reaches(p, -nvec, rot, step)]
        if spot:
            who = [r for r in who if r in spot_robots]
            if not who:
                spot = False
                rot, step = (-180, 180), 45
                who = [a.name for a in arms if a.reaches(p, -nvec, rot, step, geo, host)]
        if not who:
            continue
        if len(who) == 1 and rng.random() < 0.5:  # keep one-robot tasks, but fewer of them
            continue
        positions.append(p)
        t = {"name": "", "position": _r(p), "normal": _r(nvec), "group": group}
        if spot:
            t["process_time"] = float(rng.choice(SPOT_TIMES))
            t["allowed_robots"] = sorted(who, key=lambda n: int(n[1:]))
            t["rot_range_deg"] = [-90, 90]
            t["rot_step_deg"] = 30
        else:
            t["process_time"] = float(rng.choice(STUD_TIMES))
        tasks.append(t)
        cands.append(who)
        kinds.append("spot" if spot else "stud")

    # order along the body (stable names follow the geometry), then T001...
    order = sorted(range(len(tasks)), key=lambda i: (tasks[i]["group"], tasks[i]["position"][0],
                                                      tasks[i]["position"][1]))
    tasks = [tasks[i] for i in order]
    cands = [cands[i] for i in order]
    for i, t in enumerate(tasks, start=1):
        t["name"] = f"T{i:03d}"

    # hard cases: a few tasks restricted to one robot; per-robot process times
    for t, who in zip(tasks, cands):
        u = rng.random()
        if "allowed_robots" not in t and len(who) >= 2 and u < 0.05:
            pick = who[int(rng.integers(len(who)))]
            t["allowed_robots"] = [pick]
        elif u < 0.17:
            allowed = t.get("allowed_robots", who)
            fast = allowed[int(rng.integers(len(allowed)))]
            base = t["process_time"]
            t["process_time"] = {fast: round(base * 0.8, 2), "*": base}
    eff = [t.get("allowed_robots", who) for t, who in zip(tasks, cands)]

    # precedences (before has the lower index: acyclic), between nearby tasks
    frac = options.get("precedence_fraction")
    frac = 0.06 if frac is None else float(frac)
    n_prec = int(round(frac * len(tasks)))
    precs, used = [], set()
    P = np.array([t["position"] for t in tasks])
    tries = 0
    while len(precs) < n_prec and tries < 50 * max(1, n_prec):
        tries += 1
        i = int(rng.integers(len(tasks)))
        d = np.linalg.norm(P - P[i], axis=1)
        near = [j for j in np.argsort(d)[1:6] if d[j] < 0.8]
        if not near:
            continue
        j = int(near[int(rng.integers(len(near)))])
        a, b = min(i, j), max(i, j)
        if (a, b) in used:
            continue
        mode = ("same", "different", "either")[len(precs) % 3]
        common = set(eff[a]) & set(eff[b])
        if mode == "same" and not common:
            continue
        if mode == "different" and not any(x != y for x in eff[a] for y in eff[b]):
            continue
        used.add((a, b))
        pr = {"before": tasks[a]["name"], "after": tasks[b]["name"]}
        if mode == "same":
            pr["same_robot"] = True
        elif mode == "different":
            pr["same_robot"] = False
        precs.append(pr)

    # homes: tucked (arm up and back); some blocking (stretched over the part) when clear
    nb = options.get("blocking_homes")
    if nb is None:
        nb = 0 if num_robots < 3 else int(rng.choice([0, 1, 1, 2])) if num_robots < 6 else \
            int(rng.choice([1, 2, 2]))
    blocking = set(int(i) for i in rng.choice(len(arms), size=min(nb, len(arms)), replace=False)) \
        if nb else set()
    placed = []
    home_candidates = []
    for j, (arm, rd) in enumerate(zip(arms, robot_docs)):
        found = None
        order_h = (HOME_BLOCKING + HOME_TUCKED) if j in blocking else HOME_TUCKED
        home_candidates.append([[round(float(np.degrees(x)), 1) + 0.0 for x in
                                 arm.q_of_paper([th[0] + dq1, *th[1:]])]
                                for th in order_h for dq1 in (0, 20, -20, 40, -40)])
        for th in order_h:
            for dq1 in (0, 20, -20, 40, -40):
                q = arm.q_of_paper([th[0] + dq1, *th[1:]])
                if _home_clear(arm, q, geo, placed):
                    found = q
                    break
            if found is not None:
                break
        if found is None:
            found = arm.q_of_paper(HOME_TUCKED[0])
        placed.append(arm.skeleton(found))
        rd["home_deg"] = [round(float(np.degrees(x)), 1) + 0.0 for x in found]

    n_block = len(blocking)
    doc = {
        "name": name,
        "description": (f"Generated station (robocell.testing, seed {seed}): {num_robots} robots "
                        f"({', '.join(sorted({r['model'] for r in robot_docs}))}) on both sides of "
                        f"a {L:.1f} m body-in-white{' with a roof segment' if roof else ''}"
                        f"{' and a door fixture' if door else ''}; {num_tasks} stud/spot welds; "
                        f"{n_block} blocking home(s) requested."),
        "tools": {k: TOOLS[k] for k in sorted(set(tool_names))},
        "robots": robot_docs,
        "environment": geo.shapes,
        "task_defaults": {"rot_range_deg": [-180, 180], "rot_step_deg": 45},
        "tasks": tasks,
        "requirements": {"clearance_robot_robot": 0.02, "clearance_robot_env": 0.01,
                         "sync_stop_time": 0.15, "sync_comm_time": 0.05},
    }
    if precs:
        doc["precedences"] = precs
    doc["_home_candidates"] = home_candidates
    import copy
    return copy.deepcopy(doc)


# ----------------------------------------------------------------------------------------------
# validation and output

def validate_document(doc: dict, *, file: str | None = None):
    """Validate against the shipped JSON Schema (when `jsonschema` is installed) and load through
    `station_from_dict`; returns the Station. Raises StationError."""
    from robocell.station.io import station_from_dict
    try:
        import jsonschema
    except ImportError:  # pragma: no cover - the pydantic model is the same schema
        jsonschema = None
    if jsonschema is not None:
        import json
        from robocell.station.schema import SCHEMA_PATH
        schema = json.loads(SCHEMA_PATH.read_text())
        errors = sorted(jsonschema.Draft202012Validator(schema).iter_errors(doc),
                        key=lambda e: list(e.path))
        if errors:
            e = errors[0]
            raise StationError(f"schema violation: {e.message}", file=file,
                               key=".".join(str(x) for x in e.path) or None,
                               fix="the generator produced an invalid document (a bug)")
    return station_from_dict(doc, file=file or f"generated:{doc.get('name')}")


def station_yaml(doc: dict, header: str | None = None) -> str:
    import yaml
    text = yaml.safe_dump(doc, sort_keys=False, default_flow_style=None, width=100)
    return (f"# {header}\n" if header else "") + text


def write_station(doc: dict, path: str | Path, header: str | None = None) -> Path:
    """Write a station document as YAML, atomically (temporary file + rename)."""
    path = Path(path)
    if not path.parent.is_dir():
        raise StationError("output directory does not exist", key="--out", value=str(path),
                           fix="create the directory first or give another path")
    text = station_yaml(doc, header)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path
