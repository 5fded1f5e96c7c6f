"""CollisionWorld: robot–environment, self and robot–robot distances, and certified continuous checks.

Model/Data split (as in Pinocchio): a `CollisionWorld` is immutable after construction and can be
shared (or pickled to worker processes); every query takes a `WorldData` from `world.create_data()`
holding the per-worker buffers (kinematics data, coal request/result, caches). Passing `data=None`
uses a default data owned by the world (fine for single-threaded use).

Geometry:
- environment shapes (station.environment) are coal shapes: Box, Cylinder, Sphere, Capsule, and
  meshes as BVH (OBBRSS) models;
- robot links (tool included) are the capsules of the robot model (`model.capsules`).
  Robot-environment distances: boxes, spheres and capsules go through an exact compiled
  capsule-vs-primitive path (numba, cross-tested against coal; `use_coal=True` forces coal),
  cylinders and meshes through coal capsule-vs-shape queries behind an AABB broad phase;
  robot-robot and self distances are capsule-capsule distances compiled with numba
  (`robocell.geometry.capsules`, cross-tested against coal).
- the fixed base (link 0) is not checked against the environment: it stands on its floor/pedestal
  by design. It is checked against other robots and (non-adjacent) links of its own robot.

Distances are signed lower bounds in metres: exact when positive (up to coal's tolerance), <= 0
when shapes touch or overlap. Meshes are surfaces: a capsule entirely inside a closed mesh is not
detected (keep meshes as shells of parts, which is what car bodies are).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import coal
import numpy as np

from robocell.geometry.capsules import (PRIM_BOX, PRIM_CAPSULE, PRIM_SPHERE, batched_pair_min,
                                       capsule_distance_matrix, capsule_pair_distances,
                                       env_prim_bounds)


@dataclass(frozen=True)
class CheckResult:
    """Result of a certified check of one motion segment q(s) = q0 + s (q1 - q0), s in [0, 1].

    free: True only if the distance is certified >= clearance for every s in [0, 1].
    witness: if not free, a path parameter s where the distance is < clearance + tol
             (margin <= 0: an actual clearance violation; 0 < margin < tol: a near contact the
             check could not resolve at tolerance tol). None if free.
    margin: distance minus clearance (m) at the witness (min over links), or the smallest margin
            seen if free.
    num_queries: configurations at which distances were computed (one query = all links).
    """
    free: bool
    witness: float | None
    num_queries: int
    margin: float = np.inf


@dataclass(frozen=True)
class PairCheckResult:
    """Certified check of two robots' segments for ALL relative timings: the rectangle
    (s_a, s_b) in [0, 1]^2 of the coordination diagram. Fields as in CheckResult; the witness is a
    pair (s_a, s_b)."""
    free: bool
    witness: tuple[float, float] | None
    num_queries: int
    margin: float = np.inf


@dataclass(frozen=True, eq=False)
class _EnvShape:
    name: str
    geom: object            # coal geometry
    T: object               # coal.Transform3s, world pose
    lo: np.ndarray          # (3,) world AABB
    hi: np.ndarray


@dataclass(frozen=True, eq=False)
class _RobotGeom:
    name: str
    model: object
    cap_link: np.ndarray        # (k,) link of each capsule
    cap_radius: np.ndarray      # (k,)
    cap_half: np.ndarray        # (k,) half length
    T_link_cap: np.ndarray      # (k, 4, 4) capsule frame (z along p0->p1, origin at centre) in link
    geoms: tuple                # coal.Capsule per capsule
    env_caps: np.ndarray        # indices of capsules checked against the environment
    self_i: np.ndarray          # capsule pairs checked for self collision
    self_j: np.ndarray
    fast_capsules: bool = False  # model.capsules_world is compiled (robocell.kinematics)


@dataclass
class WorldData:
    """Per-worker buffers of a CollisionWorld (never shared between threads/processes)."""
    robot_data: dict
    request: object = field(default_factory=coal.DistanceRequest)
    result: object = field(default_factory=coal.DistanceResult)
    num_coal_calls: int = 0


def _frame_z(d: np.ndarray) -> np.ndarray:
    """A rotation matrix whose z axis is the unit vector d."""
    z = d / np.linalg.norm(d)
    helper = np.array([1.0, 0, 0]) if abs(z[0]) < 0.9 else np.array([0, 1.0, 0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def _shape_geometry(shape):
    """coal geometry and local AABB corner points of a station Shape."""
    k = shape.kind
    if k == "box":
        sx, sy, sz = shape.size
        g = coal.Box(sx, sy, sz)
        h = np.array([sx, sy, sz]) / 2
    elif k == "cylinder":
        g = coal.Cylinder(shape.radius, shape.length)
        h = np.array([shape.radius, shape.radius, shape.length / 2])
    elif k == "capsule":
        g = coal.Capsule(shape.radius, shape.length)
        h = np.array([shape.radius, shape.radius, shape.length / 2 + shape.radius])
    elif k == "sphere":
        g = coal.Sphere(shape.radius)
        h = np.full(3, shape.radius)
    elif k == "mesh":
        v = np.ascontiguousarray(shape.vertices, dtype=float)
        f = np.ascontiguousarray(shape.faces, dtype=np.int64)
        g = coal.BVHModelOBBRSS()
        g.beginModel(len(f), len(v))
        g.addVertices(v)
        g.addTriangles(f)
        g.endModel()
        return g, v
    else:
        raise ValueError(f"unknown shape kind {k!r} of shape {shape.name!r}")
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * h
    return g, corners


def _prim_arrays(prim) -> dict:
    """Arrays of the compiled environment path (see capsules.env_prim_bounds)."""
    n = len(prim)
    kind = np.empty(n, dtype=np.int64)
    R = np.empty((n, 3, 3))
    t = np.empty((n, 3))
    h = np.zeros((n, 3))
    for j, (sh, es) in enumerate(prim):
        T = np.asarray(sh.T, float)
        R[j], t[j] = T[:3, :3], T[:3, 3]
        if sh.kind == "box":
            kind[j] = PRIM_BOX
            h[j] = np.asarray(sh.size, float) / 2
        elif sh.kind == "sphere":
            kind[j] = PRIM_SPHERE
            h[j, 0] = sh.radius
        else:
            kind[j] = PRIM_CAPSULE
            h[j, 0], h[j, 2] = sh.radius, sh.length / 2
    return {"kind": kind, "R": R, "t": t, "h": h,
            "lo": np.array([es.lo for _, es in prim]), "hi": np.array([es.hi for _, es in prim])}


def _aabb_gaps(lo_a, hi_a, lo_b, hi_b):
    """Distances between AABBs: (ka, kb) lower bounds on the distance of their contents."""
    gap = np.maximum(np.maximum(lo_b[None] - hi_a[:, None], lo_a[:, None] - hi_b[None]), 0.0)
    return np.sqrt((gap * gap).sum(axis=2))


class CollisionWorld:
    """Distances and certified continuous checks for the robots of a station.

    world = CollisionWorld(station, {name: RobotModel}); data = world.create_data().
    `station` may be None with `environment=` a sequence of Shapes (tests, custom scenes).
    `use_coal=True` sends every environment query through coal (the compiled capsule-vs-box/
    sphere/capsule path is the default; both are cross-tested).
    """

    def __init__(self, station, models: dict, *, environment=None, use_coal: bool = False):
        self.station = station
        env = station.environment if environment is None else environment
        self._environment = tuple(env)
        self.models = dict(models)
        self.robot_names = tuple(self.models)
        shapes = []
        for sh in env:
            g, pts = _shape_geometry(sh)
            T = np.asarray(sh.T, float)
            wp = pts @ T[:3, :3].T + T[:3, 3]
            shapes.append(_EnvShape(sh.name, g, coal.Transform3s(T[:3, :3].copy(), T[:3, 3].copy()),
                                    wp.min(axis=0), wp.max(axis=0)))
        self._env = tuple(shapes)
        # compiled path for boxes, spheres, capsules (unless use_coal); coal for the rest
        prim = [(sh, s) for sh, s in zip(env, shapes)
                if not use_coal and sh.kind in ("box", "sphere", "capsule")]
        self._prim = _prim_arrays(prim) if prim else None
        prim_ids = {id(s) for _, s in prim}
        self._coal_shapes = tuple(s for s in shapes if id(s) not in prim_ids)
        self._coal_lo = np.array([s.lo for s in self._coal_shapes]).reshape(-1, 3)
        self._coal_hi = np.array([s.hi for s in self._coal_shapes]).reshape(-1, 3)
        self.use_coal = use_coal
        self._robots = {name: self._robot_geom(name, m) for name, m in self.models.items()}
        self._default_data = None
        req = station.requirements if station is not None else None
        self.clearance_env = req.clearance_robot_env if req is not None else 0.01
        self.clearance_robot = req.clearance_robot_robot if req is not None else 0.02

    # ---- construction ------------------------------------------------------------------------
    @staticmethod
    def _robot_geom(name, model) -> _RobotGeom:
        caps = model.capsules
        links = np.array([c.link for c in caps], dtype=np.int64)
        radius = np.array([c.radius for c in caps], float)
        half = np.empty(len(caps))
        T_lc = np.empty((len(caps), 4, 4))
        geoms = []
        for i, c in enumerate(caps):
            p0, p1 = np.asarray(c.p0, float), np.asarray(c.p1, float)
            d = p1 - p0
            L = float(np.linalg.norm(d))
            T = np.eye(4)
            T[:3, :3] = _frame_z(d) if L > 1e-12 else np.eye(3)
            T[:3, 3] = (p0 + p1) / 2
            T_lc[i], half[i] = T, L / 2
            geoms.append(coal.Capsule(float(c.radius), max(L, 1e-9)))
        env_caps = np.flatnonzero(links != 0)
        adj = {tuple(sorted(p)) for p in model.adjacent_pairs}
        si, sj = [], []
        for i in range(len(caps)):
            for j in range(i + 1, len(caps)):
                li, lj = links[i], links[j]
                if li != lj and (min(li, lj), max(li, lj)) not in adj:
                    si.append(i)
                    sj.append(j)
        fast = hasattr(model, "capsules_world_batch")
        return _RobotGeom(name, model, links, radius, half, T_lc, tuple(geoms), env_caps,
                          np.array(si, dtype=np.int64), np.array(sj, dtype=np.int64), fast)

    def create_data(self) -> WorldData:
        return WorldData({name: m.create_data() for name, m in self.models.items()})

    def _data(self, data):
        if data is not None:
            return data
        if self._default_data is None:
            self._default_data = self.create_data()
        return self._default_data

    def __getstate__(self):  # coal objects do not pickle: rebuild them in the worker
        return {"station": self.station, "models": self.models, "env": self._environment,
                "use_coal": self.use_coal}

    def __setstate__(self, state):
        self.__init__(state["station"], state["models"], environment=state["env"],
                      use_coal=state["use_coal"])

    @property
    def num_env_shapes(self) -> int:
        return len(self._env)

    # ---- robot placement ---------------------------------------------------------------------
    def _cap_frames(self, rg: _RobotGeom, q, rdata) -> np.ndarray:
        """World frames of the capsules (k, 4, 4)."""
        T_links = rg.model.link_poses(np.asarray(q, float), rdata)
        return np.einsum("kij,kjl->kil", T_links[rg.cap_link], rg.T_link_cap)

    @staticmethod
    def _cap_ends(rg: _RobotGeom, T_caps, idx=None):
        half = rg.cap_half if idx is None else rg.cap_half[idx]
        z = T_caps[:, :3, 2] * half[:, None]
        c = T_caps[:, :3, 3]
        return c - z, c + z

    def _ends(self, rg: _RobotGeom, q, rdata):
        """World capsule segment ends (a (k,3), b (k,3)) at q (compiled FK when the model has it)."""
        if rg.fast_capsules:
            a, b, _ = rg.model.capsules_world(np.asarray(q, float), rdata)
            return np.ascontiguousarray(a, float), np.ascontiguousarray(b, float)
        return self._cap_ends(rg, self._cap_frames(rg, q, rdata))

    def capsules(self, robot: str, q, data=None):
        """World capsules of a robot at q: (a (k,3), b (k,3), r (k,), link (k,))."""
        rg = self._robots[robot]
        d = self._data(data)
        a, b = self._ends(rg, q, d.robot_data[robot])
        return a, b, rg.cap_radius, rg.cap_link

    # ---- static queries ----------------------------------------------------------------------
    def _env_cap_lb(self, rg, q, rdata, data, cap=np.inf, stop_below=-np.inf, ends=None) -> np.ndarray:
        """Per-capsule lower bounds (k,) on the distance (m) to the environment.

        Exact where below `cap` (scalar or (k,)); capsules not checked (base) get +inf. Boxes,
        spheres and capsules go through the compiled path (env_prim_bounds), cylinders and meshes
        through coal behind an AABB broad phase. Once one capsule is below `stop_below` the query
        stops: the minimum is then below stop_below, the other entries are not bounds.
        """
        k = len(rg.cap_link)
        cap = np.ascontiguousarray(np.broadcast_to(np.asarray(cap, float), (k,)))
        a, b = self._ends(rg, q, rdata) if ends is None else ends
        if self._prim is not None:
            p = self._prim
            out = env_prim_bounds(a, b, rg.cap_radius, rg.env_caps, p["kind"], p["R"], p["t"], p["h"],
                                  p["lo"], p["hi"], cap, float(stop_below))
        else:
            out = np.full(k, np.inf)
        if not self._coal_shapes or out.min(initial=np.inf) < stop_below:
            return out
        idx = rg.env_caps
        r = rg.cap_radius[idx, None]
        lo = np.minimum(a[idx], b[idx]) - r
        hi = np.maximum(a[idx], b[idx]) + r
        gaps = _aabb_gaps(lo, hi, self._coal_lo, self._coal_hi)
        cand = gaps < np.minimum(cap[idx], out[idx])[:, None]
        # pairs that are no candidate keep their (valid) AABB lower bound
        out[idx] = np.minimum(out[idx], np.where(cand, np.inf, gaps).min(axis=1))
        req, res = data.request, data.result
        T_caps = self._cap_frames(rg, q, rdata) if cand.any() else None
        for row in np.flatnonzero(cand.any(axis=1)):
            i = idx[row]
            cols = np.flatnonzero(cand[row])
            if len(cols) > 1:
                cols = cols[np.argsort(gaps[row, cols])]
            Tc = T_caps[i]
            T = coal.Transform3s(Tc[:3, :3].copy(), Tc[:3, 3].copy())
            best = out[i]
            for j in cols:
                if gaps[row, j] >= best:
                    break
                sh = self._coal_shapes[j]
                res.clear()  # coal's BVH traversal prunes with the previous min_distance otherwise
                d = coal.distance(rg.geoms[i], T, sh.geom, sh.T, req, res)
                data.num_coal_calls += 1
                if d < best:
                    best = d
            out[i] = best
            if best < stop_below:
                break
        return out

    def env_link_distances(self, robot: str, q, data=None) -> np.ndarray:
        """Distance (m) of each capsule of the robot to the environment, (k,); +inf for the base."""
        rg = self._robots[robot]
        d = self._data(data)
        return self._env_cap_lb(rg, q, d.robot_data[robot], d)

    def env_distance(self, robot: str, q, data=None, *, upto: float = np.inf) -> float:
        """Minimum distance (m) between the robot (links 1.., tool included) and the environment.

        With `upto`, the value is exact only when below `upto` (otherwise some value >= upto): this
        is much faster for clearance tests (`env_distance(r, q, upto=clearance) >= clearance`).
        """
        rg = self._robots[robot]
        d = self._data(data)
        return float(self._env_cap_lb(rg, q, d.robot_data[robot], d, cap=upto).min(initial=np.inf))

    def env_closest(self, robot: str, q, data=None) -> tuple[float, str, str]:
        """(distance m, link, shape name) of the robot part nearest to the environment at q, for
        messages: link is "link k" (k = 1..6), or "tool" for a tool capsule. ("", "") when the
        environment is empty. Coal queries over every shape: a diagnostic, not for hot loops."""
        rg = self._robots[robot]
        d = self._data(data)
        per = self._env_cap_lb(rg, q, d.robot_data[robot], d)
        if not len(self._env) or not np.isfinite(per.min(initial=np.inf)):
            return float(per.min(initial=np.inf)), "", ""
        i = int(np.argmin(per))
        T_caps = self._cap_frames(rg, q, d.robot_data[robot])
        Tc = coal.Transform3s(T_caps[i][:3, :3].copy(), T_caps[i][:3, 3].copy())
        best, name = np.inf, ""
        for sh in self._env:
            d.result.clear()
            dist = coal.distance(rg.geoms[i], Tc, sh.geom, sh.T, d.request, d.result)
            if dist < best:
                best, name = dist, sh.name
        cap = rg.model.capsules[i]
        cname = getattr(cap, "name", "") or ""
        link = (f"tool shape {cname[5:]}" if cname.startswith("tool:") else
                f"link {int(rg.cap_link[i])}")
        return float(per[i]), link, name

    def self_distance(self, robot: str, q, data=None) -> float:
        """Minimum distance (m) between non-adjacent links of one robot (+inf if no pair)."""
        rg = self._robots[robot]
        if len(rg.self_i) == 0:
            return np.inf
        a, b, r, _ = self.capsules(robot, q, data)
        return float(capsule_pair_distances(a, b, r, a, b, r, rg.self_i, rg.self_j).min())

    def pair_distance(self, robot_a: str, q_a, robot_b: str, q_b, data=None) -> float:
        """Minimum distance (m) between two robots (all capsules, bases and tools included)."""
        a0, a1, ra, _ = self.capsules(robot_a, q_a, data)
        b0, b1, rb, _ = self.capsules(robot_b, q_b, data)
        return float(capsule_distance_matrix(a0, a1, ra, b0, b1, rb).min())

    # ---- batched queries (many configurations of one robot) ----------------------------------
    def env_distances(self, robot: str, Q, data=None, *, upto: float = np.inf) -> np.ndarray:
        """env_distance for each row of Q (n, 6) -> (n,). `upto` as in env_distance."""
        return np.array([self.env_distance(robot, q, data, upto=upto) for q in np.atleast_2d(Q)])

    def self_distances(self, robot: str, Q, data=None) -> np.ndarray:
        """self_distance for each row of Q (n, 6) -> (n,) (one compiled loop over all pairs)."""
        rg = self._robots[robot]
        Q = np.atleast_2d(np.asarray(Q, float))
        if len(rg.self_i) == 0:
            return np.full(len(Q), np.inf)
        if hasattr(rg.model, "capsules_world_batch"):  # compiled batch FK of robocell.kinematics
            A, B, _ = rg.model.capsules_world_batch(Q)
            A, B = np.ascontiguousarray(A, float), np.ascontiguousarray(B, float)
        else:
            A = np.empty((len(Q), len(rg.cap_link), 3))
            B = np.empty_like(A)
            for n, q in enumerate(Q):
                A[n], B[n], _, _ = self.capsules(robot, q, data)
        return batched_pair_min(A, B, rg.cap_radius, A, B, rg.cap_radius, rg.self_i, rg.self_j)

    def is_free(self, robot: str, q, data=None, *, clearance: float | None = None,
                self_clearance: float = 0.0) -> bool:
        """True if q keeps `clearance` (default: the station's robot-environment clearance) to the
        environment and `self_clearance` between non-adjacent links."""
        c = self.clearance_env if clearance is None else clearance
        return (self.self_distance(robot, q, data) >= self_clearance
                and self.env_distance(robot, q, data, upto=c) >= c)

    # ---- certified continuous checks (robocell.geometry.continuous) --------------------------
    def check_segment_env(self, robot: str, q0, q1, clearance: float | None = None, data=None,
                          **kw) -> CheckResult:
        """Certified check of the straight motion q0 -> q1 against the environment (and self);
        see robocell.geometry.continuous.check_segment_env."""
        from robocell.geometry.continuous import check_segment_env
        return check_segment_env(self, robot, q0, q1, clearance, data, **kw)

    def check_segment_pair(self, robot_a: str, qa0, qa1, robot_b: str, qb0, qb1,
                           clearance: float | None = None, data=None, **kw) -> PairCheckResult:
        """Certified check of two robots' segments for all relative timings;
        see robocell.geometry.continuous.check_segment_pair."""
        from robocell.geometry.continuous import check_segment_pair
        return check_segment_pair(self, robot_a, qa0, qa1, robot_b, qb0, qb1, clearance, data, **kw)

    def motion_bounds(self, robot: str, q0, q1) -> np.ndarray:
        """Per-capsule bound (m) on the displacement of any capsule point along q0 -> q1."""
        rg = self._robots[robot]
        return np.asarray(rg.model.motion_bound(np.asarray(q0, float), np.asarray(q1, float)))[rg.cap_link]
