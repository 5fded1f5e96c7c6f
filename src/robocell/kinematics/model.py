"""RobotModel: kinematics, link capsules and IK of one robot placed in a cell (immutable).

Frames: world (cell floor, z up) -> robot base (`T_world_base`, the manufacturer's base frame)
-> link frames 1..6 (see `robocell.kinematics.opw`) -> flange (z out of the flange; for every
catalog robot exactly the ROS-Industrial `tool0` frame, see docs/robots.md) -> TCP
(`T_flange_tcp`). Link 7 is the tool: its frame is the flange frame, its capsules bound the tool
shapes. Units m, rad.

Model/Data split as in Pinocchio: the model is never mutated; per-worker buffers come from
`create_data()` and every query takes an optional `data` (a fresh one is made when omitted).
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from robocell.errors import StationError
from robocell.kinematics import _fk
from robocell.kinematics.capsules import (Capsule, motion_radii, opw_link_capsules,
                                          tool_capsules)
from robocell.kinematics.opw import OPWParameters, opw_chain

NUM_LINKS = 8
TWO_PI = 2.0 * np.pi


class RobotData:
    """Per-worker buffers of one RobotModel (Pinocchio Data + numpy scratch)."""

    def __init__(self, model: "RobotModel"):
        k = len(model.capsules)
        self.pin_data = model.pin_model.createData()
        self.q = np.zeros((1, 6))
        self.poses = np.zeros((1, NUM_LINKS, 4, 4))
        self.tcp = np.zeros((1, 4, 4))
        self.cap_a = np.zeros((1, k, 3))
        self.cap_b = np.zeros((1, k, 3))


def _frozen(a, shape=None, name="array") -> np.ndarray:
    a = np.array(a, dtype=float)
    if shape is not None and a.shape != shape:
        raise StationError(f"{name} must have shape {shape}", key=name, value=a.shape,
                           fix=f"give {shape[0] if len(shape) == 1 else shape} numbers")
    a.setflags(write=False)
    return a


def _check_rigid(T, key: str) -> np.ndarray:
    T = np.asarray(T, dtype=float)
    if T.shape != (4, 4):
        raise StationError("pose must be a 4x4 matrix", key=key, value=np.shape(T),
                           fix="give a homogeneous transform [[R, t], [0, 0, 0, 1]]")
    T = np.ascontiguousarray(T)
    if _fk.rigid_error(T) > 1e-6:
        raise StationError("pose is not a finite rigid transform (rotation part not orthonormal, "
                           "det not +1, or last row not 0 0 0 1)", key=key,
                           value=np.round(T, 6).tolist(),
                           fix="orthonormalize the rotation (det +1), last row 0 0 0 1")
    return T


def _nearest_rigid(T: np.ndarray) -> np.ndarray:
    """T with its rotation projected onto the nearest rotation (SVD) if it is off by > 1e-13
    (poses read from files with rounded decimals)."""
    if _fk.rigid_error(np.ascontiguousarray(T)) <= 1e-13:
        return T
    T = np.array(T, float)
    U, _, Vt = np.linalg.svd(T[:3, :3])
    T[:3, :3] = U @ Vt
    T[3] = (0.0, 0.0, 0.0, 1.0)
    return T


class RobotModel:
    """One robot with its base pose and tool. Build with `build_robot_model(setup)`.

    Public attributes (read-only numpy arrays, rad / rad/s / rad/s^2 / m):
      name, model_name, num_joints (6), num_links (8: 0 base, 1..6 arm, 7 tool),
      q_min, q_max, qd_max, qdd_max, q_home, T_world_base, T_flange_tcp,
      capsules (tuple of Capsule in link frames), capsule_links, capsule_p0, capsule_p1,
      capsule_radii (arrays of the same), radii (num_links, 6), adjacent_pairs,
      pin_model (Pinocchio model in the base frame, frames "flange" and "tcp"), opw, spec,
      tool_shapes (the original tool shapes, flange frame).
    """

    num_joints = 6
    num_links = NUM_LINKS

    def __init__(self, *, name, model_name, q_min, q_max, qd_max, qdd_max, q_home, T_world_base,
                 T_flange_tcp, opw: OPWParameters | None = None, chain=None, link_capsules=None,
                 tool=None, spec=None, urdf=None):
        """`opw` (analytic IK; chain and capsules from the OPW parameters unless given) and/or
        `chain` = (M (6,4,4), axes (6,3), T_6_flange (4,4)) with `link_capsules` (URDF robots;
        without `opw` the IK is numerical). With both, the chain must have the same flange
        kinematics as the OPW parameters (checked by `robocell.kinematics.urdf`)."""
        self.name = name
        self.model_name = model_name
        self.opw = opw
        self.spec = spec
        self.urdf = urdf          # UrdfInfo for URDF robots (path, Pinocchio models, meshes)
        self.q_min = _frozen(q_min, (6,), f"robots.{name}.q_min")
        self.q_max = _frozen(q_max, (6,), f"robots.{name}.q_max")
        self.qd_max = _frozen(qd_max, (6,), f"robots.{name}.qd_max")
        self.qdd_max = _frozen(qdd_max, (6,), f"robots.{name}.qdd_max")
        self.q_home = _frozen(q_home, (6,), f"robots.{name}.q_home")
        self.T_world_base = _frozen(_nearest_rigid(_check_rigid(T_world_base,
                                                                f"robots.{name}.base")))
        self.T_flange_tcp = _frozen(_nearest_rigid(_check_rigid(T_flange_tcp,
                                                                f"robots.{name}.tool.tcp")))
        self._T_base_world = _frozen(np.linalg.inv(self.T_world_base))
        self._T_tcp_flange = _frozen(np.linalg.inv(self.T_flange_tcp))
        if chain is None:
            M, axes, T6f = opw_chain(opw)
        else:
            M, axes, T6f = (np.asarray(a, float) for a in chain)
        if link_capsules is None:
            link_capsules = opw_link_capsules(opw)
        self._M = np.ascontiguousarray(M)
        self._axes = np.ascontiguousarray(axes)
        self._T6f = np.ascontiguousarray(T6f)
        self._Twb = np.ascontiguousarray(self.T_world_base)
        self._Tft = np.ascontiguousarray(self.T_flange_tcp)
        for a in (self._M, self._axes, self._T6f, self._Twb, self._Tft):
            a.setflags(write=False)
        self.tool_shapes = tuple(tool.shapes) if tool is not None else ()
        caps = list(link_capsules) + tool_capsules(tool, link=7)
        for c in caps:
            c.p0.setflags(write=False)
            c.p1.setflags(write=False)
        self.capsules: tuple[Capsule, ...] = tuple(caps)
        self.capsule_links = np.array([c.link for c in caps], dtype=np.int64)
        self.capsule_p0 = _frozen(np.array([c.p0 for c in caps]).reshape(-1, 3))
        self.capsule_p1 = _frozen(np.array([c.p1 for c in caps]).reshape(-1, 3))
        self.capsule_radii = _frozen(np.array([c.radius for c in caps]))
        self.capsule_links.setflags(write=False)
        self.radii = _frozen(motion_radii(M, axes, T6f, caps, NUM_LINKS))
        self.pin_model = self._build_pinocchio(M, axes, T6f)
        self._opw_robot = None
        self.adjacent_pairs = frozenset(self._adjacent_pairs())
        # upper bound on the configurations one analytic branch expands to (turns per joint)
        span = self.q_max - self.q_min
        self._turns_cap = int(np.prod(np.floor(span / TWO_PI + 1e-9) + 1))
        self._frozen = True

    def __setattr__(self, key, value):
        if getattr(self, "_frozen", False):
            raise AttributeError(f"RobotModel is immutable (tried to set {key!r})")
        object.__setattr__(self, key, value)

    def __repr__(self):
        return f"RobotModel({self.name!r}, model={self.model_name!r})"

    def __getstate__(self):
        """Picklable (process pools): the py-opw-kinematics solver is rebuilt on demand."""
        state = dict(self.__dict__)
        state["_opw_robot"] = None
        return state

    def __setstate__(self, state):
        object.__setattr__(self, "__dict__", state)

    # ---------------------------------------------------------------- construction helpers
    def _build_pinocchio(self, M, axes, T6f) -> pin.Model:
        model = pin.Model()
        model.name = self.model_name
        parent = 0
        prev_frame = 0
        for j in range(6):
            a = axes[j]
            if np.allclose(a, [0, 0, 1]):
                jm = pin.JointModelRZ()
            elif np.allclose(a, [0, 1, 0]):
                jm = pin.JointModelRY()
            elif np.allclose(a, [1, 0, 0]):
                jm = pin.JointModelRX()
            else:
                jm = pin.JointModelRevoluteUnaligned(*a)
            placement = pin.SE3(M[j, :3, :3].copy(), M[j, :3, 3].copy())
            parent = model.addJoint(parent, jm, placement, f"joint_{j + 1}")
            model.lowerPositionLimit[j] = self.q_min[j]
            model.upperPositionLimit[j] = self.q_max[j]
            model.velocityLimit[j] = self.qd_max[j]
            jf = model.addJointFrame(parent, prev_frame)
            model.appendBodyToJoint(parent, pin.Inertia.Zero(), pin.SE3.Identity())
            prev_frame = model.addBodyFrame(f"link_{j + 1}", parent, pin.SE3.Identity(), jf)
        T6f_se3 = pin.SE3(T6f[:3, :3].copy(), T6f[:3, 3].copy())
        fid = model.addFrame(pin.Frame("flange", parent, model.getFrameId("link_6"), T6f_se3,
                                       pin.FrameType.OP_FRAME))
        T6t = T6f @ self.T_flange_tcp
        model.addFrame(pin.Frame("tcp", parent, fid, pin.SE3(T6t[:3, :3].copy(), T6t[:3, 3].copy()),
                                 pin.FrameType.OP_FRAME))
        return model

    def _adjacent_pairs(self) -> set[tuple[int, int]]:
        """Consecutive links; the spherical wrist (forearm 4 - flange 6: the flange turns inside
        the wrist housing) and the tool with the wrist (5, 7); and links two apart whose capsules
        overlap at q = 0 (their shared joint region: they overlap in every configuration)."""
        pairs = {(i, i + 1) for i in range(NUM_LINKS - 1)}
        pairs |= {(4, 6), (5, 7)}
        a, b, r = self.capsules_world(np.zeros(6))
        for i in range(NUM_LINKS - 2):
            j = i + 2
            for u in np.flatnonzero(self.capsule_links == i):
                for v in np.flatnonzero(self.capsule_links == j):
                    if _segment_distance(a[u], b[u], a[v], b[v]) < r[u] + r[v]:
                        pairs.add((i, j))
        return pairs

    # ---------------------------------------------------------------- data and FK
    def create_data(self) -> RobotData:
        return RobotData(self)

    def _q1(self, q, data: RobotData) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if q.shape != (6,):
            raise ValueError(f"{self.name}: q must have shape (6,), got {q.shape}")
        data.q[0] = q
        return data.q

    def link_poses(self, q, data: RobotData | None = None, copy: bool = True) -> np.ndarray:
        """(8, 4, 4) world pose of each link frame at q. copy=False returns a view of the buffer
        in `data` (valid until the next call with that data; saves an allocation)."""
        data = data or self.create_data()
        _fk.link_poses_kernel(self._q1(q, data), self._M, self._axes, self._Twb, self._T6f,
                              data.poses)
        return data.poses[0].copy() if copy else data.poses[0]

    def fk(self, q, data: RobotData | None = None) -> np.ndarray:
        """(4, 4) T_world_tcp at q (rad)."""
        data = data or self.create_data()
        _fk.tcp_kernel(self._q1(q, data), self._M, self._axes, self._Twb, self._T6f, self._Tft,
                       data.poses, data.tcp)
        return data.tcp[0].copy()

    def fk_flange(self, q, data: RobotData | None = None) -> np.ndarray:
        """(4, 4) T_world_flange at q."""
        data = data or self.create_data()
        _fk.link_poses_kernel(self._q1(q, data), self._M, self._axes, self._Twb, self._T6f,
                              data.poses)
        return data.poses[0, 7].copy()

    def capsules_world(self, q, data: RobotData | None = None, copy: bool = True):
        """Capsules at q in the world: (a (k, 3), b (k, 3), radii (k,)); capsule i is on link
        `capsule_links[i]`. copy=False returns views of the buffers in `data` (valid until the
        next call with that data)."""
        data = data or self.create_data()
        _fk.capsules_kernel(self._q1(q, data), self._M, self._axes, self._Twb, self._T6f,
                            self.capsule_links, self.capsule_p0, self.capsule_p1, data.poses,
                            data.cap_a, data.cap_b)
        if copy:
            return data.cap_a[0].copy(), data.cap_b[0].copy(), self.capsule_radii
        return data.cap_a[0], data.cap_b[0], self.capsule_radii

    # ---------------------------------------------------------------- batch versions
    def _Q(self, Q) -> np.ndarray:
        Q = np.ascontiguousarray(Q, dtype=float)
        if Q.ndim != 2 or Q.shape[1] != 6:
            raise ValueError(f"{self.name}: Q must have shape (n, 6), got {Q.shape}")
        return Q

    def link_poses_batch(self, Q) -> np.ndarray:
        """(n, 8, 4, 4) world link poses for n configurations Q (n, 6)."""
        Q = self._Q(Q)
        out = np.empty((Q.shape[0], NUM_LINKS, 4, 4))
        _fk.link_poses_kernel(Q, self._M, self._axes, self._Twb, self._T6f, out)
        return out

    def fk_batch(self, Q) -> np.ndarray:
        """(n, 4, 4) T_world_tcp for n configurations."""
        Q = self._Q(Q)
        poses = np.empty((Q.shape[0], NUM_LINKS, 4, 4))
        out = np.empty((Q.shape[0], 4, 4))
        _fk.tcp_kernel(Q, self._M, self._axes, self._Twb, self._T6f, self._Tft, poses, out)
        return out

    def capsules_world_batch(self, Q):
        """(a (n, k, 3), b (n, k, 3), radii (k,)) capsules for n configurations."""
        Q = self._Q(Q)
        n, k = Q.shape[0], len(self.capsules)
        poses = np.empty((n, NUM_LINKS, 4, 4))
        a = np.empty((n, k, 3))
        b = np.empty((n, k, 3))
        _fk.capsules_kernel(Q, self._M, self._axes, self._Twb, self._T6f, self.capsule_links,
                            self.capsule_p0, self.capsule_p1, poses, a, b)
        return a, b, self.capsule_radii

    # ---------------------------------------------------------------- Pinocchio
    def pin_fk(self, q, data: RobotData | None = None, frame: str = "tcp") -> np.ndarray:
        """(4, 4) world pose of a Pinocchio frame ("tcp", "flange", "link_1".."link_6")."""
        data = data or self.create_data()
        q = np.asarray(q, float)
        pin.framesForwardKinematics(self.pin_model, data.pin_data, q)
        fid = self.pin_model.getFrameId(frame)
        return self.T_world_base @ data.pin_data.oMf[fid].homogeneous

    def jacobian(self, q, data: RobotData | None = None, frame: str = "tcp") -> np.ndarray:
        """(6, 6) frame Jacobian [v; w] of `frame` at q, in the world axes at the frame origin
        (Pinocchio LOCAL_WORLD_ALIGNED, rotated into the world)."""
        data = data or self.create_data()
        q = np.asarray(q, float)
        fid = self.pin_model.getFrameId(frame)
        J = pin.computeFrameJacobian(self.pin_model, data.pin_data, q, fid,
                                     pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        R = self.T_world_base[:3, :3]
        out = np.empty((6, 6))
        out[:3] = R @ J[:3]
        out[3:] = R @ J[3:]
        return out

    # ---------------------------------------------------------------- limits, motion bound
    def within_limits(self, q, tol: float = 1e-9) -> bool:
        q = np.asarray(q, float)
        return bool(np.all(q >= self.q_min - tol) and np.all(q <= self.q_max + tol))

    def motion_bound(self, q_a, q_b) -> np.ndarray:
        """(8,) certified upper bound (m) on how far any point of each link (capsule surfaces
        included) moves while q goes linearly from q_a to q_b: radii @ |q_b - q_a|."""
        dq = np.abs(np.asarray(q_b, float) - np.asarray(q_a, float))
        return self.radii @ dq

    def motion_bound_local(self, q_a, q_b, data: RobotData | None = None) -> np.ndarray:
        """(8,) a tighter certified bound than `motion_bound` for the linear move q_a -> q_b,
        using the actual start (and end) configuration:

            sum_j |dq_j| * min(r[L, j], D_j(q) + sum_{k > j} r[L, k] |dq_k|)

        with D_j(q) the largest distance of link L's capsules from joint j's axis at q (the
        distance can grow along the move by at most the motion of the link relative to joint j's
        frame, which only joints k > j cause). Evaluated from both ends, the smaller is kept. For
        short moves it approaches the exact first-order displacement.
        """
        data = data or self.create_data()
        dq = np.abs(np.asarray(q_b, float) - np.asarray(q_a, float))
        out = np.empty(NUM_LINKS)
        best = None
        for q in (q_a, q_b):
            _fk.link_poses_kernel(self._q1(q, data), self._M, self._axes, self._Twb, self._T6f,
                                  data.poses)
            _fk.local_motion_bound(data.poses[0], self._axes, self.capsule_links,
                                   self.capsule_p0, self.capsule_p1, self.capsule_radii,
                                   self.radii, dq, out)
            best = out.copy() if best is None else np.minimum(best, out)
        return best

    def motion_bound_batch(self, Q_a, Q_b) -> np.ndarray:
        """(n, 8) motion_bound for n pairs of configurations (n, 6)."""
        dQ = np.abs(np.asarray(Q_b, float) - np.asarray(Q_a, float))
        return dQ @ self.radii.T

    # ---------------------------------------------------------------- IK
    def _opw(self):
        if self._opw_robot is None:
            from py_opw_kinematics import KinematicModel, Robot
            p = self.opw
            km = KinematicModel(a1=p.a1, a2=p.a2, b=p.b, c1=p.c1, c2=p.c2, c3=p.c3, c4=p.c4,
                                offsets=tuple(float(o) for o in p.offsets),
                                flip_axes=tuple(s < 0 for s in p.signs))
            object.__setattr__(self, "_opw_robot", Robot(km, degrees=False)._robot)
        return self._opw_robot

    def ik_branches(self, T_base_flange) -> np.ndarray:
        """(k, 6) the analytic OPW solutions (py-opw-kinematics, angles wrapped to (-pi, pi]) for a
        flange pose in the base frame; no limits, no turns, unverified."""
        T = np.ascontiguousarray(T_base_flange, dtype=float)
        if self.opw is None:
            from robocell.kinematics.numeric_ik import numeric_ik
            return numeric_ik(self, self.T_world_base @ T @ self.T_flange_tcp, wrap=True)
        sols = self._opw().inverse(T, None, None)
        if not sols:
            return np.zeros((0, 6))
        return _fk.wrap_finite(np.array(sols, dtype=float).reshape(-1, 6))

    def ik(self, T_world_tcp, tol: float = 1e-9, data: RobotData | None = None) -> np.ndarray:
        """(k, 6) every configuration reaching T_world_tcp within the joint limits.

        All analytic branches (up to 8), each joint expanded to every turn q + 2*pi*n inside its
        limits (joints with range > 2*pi give one solution per turn). Each solution is checked
        with the forward kinematics (position error <= tol m, rotation matrix entries <= tol);
        one Newton step polishes solutions that miss by a little. Deterministic order: branch,
        then turns ascending. Empty (0, 6) when unreachable. A target whose rotation is
        orthonormal only to ~1e-6 (rounded input) is first projected onto the nearest rotation
        (SVD), and the solutions are verified against that projection.
        """
        T = _nearest_rigid(_check_rigid(T_world_tcp, f"{self.name}: T_world_tcp"))
        B = self.ik_branches(self._T_base_world @ T @ self._T_tcp_flange)
        if len(B) == 0:
            return np.zeros((0, 6))
        cap = len(B) * self._turns_cap
        out = np.empty((cap, 6))
        near = np.empty((cap, 6))
        owner = np.zeros(len(B), np.int64)
        out_owner = np.empty(cap, np.int64)
        near_owner = np.empty(cap, np.int64)
        n, n_near = _fk.ik_expand_verify(B, owner, self.q_min, self.q_max, self._M, self._axes,
                                         self._Twb, self._T6f, self._Tft, T[None], tol, 1e-7,
                                         out, out_owner, near, near_owner)
        if n_near:
            return _dedupe(np.vstack([out[:n], self._polish(near[:n_near], T, tol, data)]))
        return out[:n].copy()

    def ik_many(self, T_world_tcp, tol: float = 1e-9, data: RobotData | None = None):
        """`ik` for m targets (m, 4, 4) at once: a list of m arrays (k_i, 6). Faster than a loop
        of `ik` (one compiled call expands and verifies all branches of all targets)."""
        Ts = np.asarray(T_world_tcp, float)
        if Ts.ndim != 3 or Ts.shape[1:] != (4, 4):
            raise ValueError(f"{self.name}: targets must have shape (m, 4, 4), got {Ts.shape}")
        Ts = np.array([_nearest_rigid(_check_rigid(T, f"{self.name}: T_world_tcp[{i}]"))
                       for i, T in enumerate(Ts)]).reshape(-1, 4, 4)
        T_bf = self._T_base_world @ Ts @ self._T_tcp_flange
        if self.opw is None:
            Bs = [self.ik_branches(T) for T in T_bf]
        else:
            inv = self._opw().inverse
            Bs = [np.array(inv(T, None, None), dtype=float).reshape(-1, 6) for T in T_bf]
        counts = [len(B) for B in Bs]
        if sum(counts) == 0:
            return [np.zeros((0, 6)) for _ in Ts]
        B = np.concatenate(Bs, axis=0)
        owner = np.repeat(np.arange(len(Ts)), counts)
        finite = np.isfinite(B).all(axis=1)
        B = np.ascontiguousarray(np.pi - (np.pi - B[finite]) % TWO_PI)
        owner = np.ascontiguousarray(owner[finite])
        cap = len(B) * self._turns_cap
        out = np.empty((cap, 6))
        out_owner = np.empty(cap, np.int64)
        near = np.empty((cap, 6))
        near_owner = np.empty(cap, np.int64)
        n, n_near = _fk.ik_expand_verify(B, owner, self.q_min, self.q_max, self._M, self._axes,
                                         self._Twb, self._T6f, self._Tft,
                                         np.ascontiguousarray(Ts), tol, 1e-7, out, out_owner,
                                         near, near_owner)
        # rows come grouped by target, in target order
        bounds = np.searchsorted(out_owner[:n], np.arange(len(Ts) + 1))
        result = [out[bounds[i]:bounds[i + 1]].copy() for i in range(len(Ts))]
        if n_near:
            for i in sorted(set(near_owner[:n_near].tolist())):
                fixed = self._polish(near[:n_near][near_owner[:n_near] == i], Ts[i], tol, data)
                result[i] = _dedupe(np.vstack([result[i], fixed]))
        return result

    def _polish(self, Q, T, tol, data) -> np.ndarray:
        """Up to three Gauss-Newton steps (Pinocchio Jacobian) on near-miss solutions (near
        singularities the analytic solution loses digits); keeps those that then verify."""
        data = data or self.create_data()
        keep = []
        for q in Q:
            q = q.copy()
            for _ in range(3):
                Tq = self.fk(q, data)
                err = np.concatenate([T[:3, 3] - Tq[:3, 3], pin.log3(T[:3, :3] @ Tq[:3, :3].T)])
                q = q + np.linalg.lstsq(self.jacobian(q, data), err, rcond=None)[0]
            Tq = self.fk(q, data)
            if np.abs(Tq[:3] - T[:3]).max() <= tol and self.within_limits(q, tol=1e-12):
                keep.append(np.clip(q, self.q_min, self.q_max))
        return np.array(keep).reshape(-1, 6)


def _dedupe(Q: np.ndarray, eps: float = 1e-7) -> np.ndarray:
    """Drop configurations within eps (max joint difference) of an earlier one."""
    if len(Q) < 2:
        return Q.reshape(-1, 6)
    D = np.abs(Q[:, None, :] - Q[None, :, :]).max(axis=2)
    dup = np.any(np.tril(D < eps, k=-1), axis=1)
    return Q[~dup]


def _segment_distance(p1, q1, p2, q2) -> float:
    """Distance between segments p1-q1 and p2-q2 (Ericson, Real-Time Collision Detection 5.1.9)."""
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a, e, f = d1 @ d1, d2 @ d2, d2 @ r
    if a <= 1e-15 and e <= 1e-15:
        return float(np.linalg.norm(r))
    if a <= 1e-15:
        s, t = 0.0, np.clip(f / e, 0.0, 1.0)
    else:
        c = d1 @ r
        if e <= 1e-15:
            t, s = 0.0, np.clip(-c / a, 0.0, 1.0)
        else:
            b = d1 @ d2
            den = a * e - b * b
            s = np.clip((b * f - c * e) / den, 0.0, 1.0) if den > 1e-15 else 0.0
            t = (b * s + f) / e
            if t < 0.0:
                t, s = 0.0, np.clip(-c / a, 0.0, 1.0)
            elif t > 1.0:
                t, s = 1.0, np.clip((b - c) / a, 0.0, 1.0)
    return float(np.linalg.norm((p1 + d1 * s) - (p2 + d2 * t)))


def build_robot_model(setup) -> RobotModel:
    """The RobotModel of a `robocell.station.model.RobotSetup` (catalog model; base pose, tool,
    limits, speeds and home from the setup).

    The setup's joint limits must lie inside the catalog's mechanical limits; a StationError
    names the robot, the key, the value and the fix otherwise.
    """
    from robocell.robots.catalog import get_spec
    if getattr(setup, "urdf_path", None) or str(setup.model).lower().endswith((".urdf", ".xacro")):
        from robocell.kinematics.urdf import build_urdf_model
        return build_urdf_model(setup)
    spec = get_spec(setup.model)
    key = f"robots.{setup.name}"
    arrays = {}
    for field in ("q_min", "q_max", "qd_max", "qdd_max", "q_home"):
        v = np.asarray(getattr(setup, field), float)
        if v.shape != (6,) or not np.all(np.isfinite(v)):
            raise StationError(f"{field} must be 6 finite numbers", key=f"{key}.{field}",
                               value=getattr(setup, field), fix="give one value per joint (rad)")
        arrays[field] = v
    tol = 1e-6
    if np.any(arrays["q_min"] < spec.q_min - tol) or np.any(arrays["q_max"] > spec.q_max + tol):
        raise StationError(f"joint limits exceed the mechanical limits of {spec.name}",
                           key=f"{key}.q_min/q_max",
                           value=[np.degrees(arrays["q_min"]).round(2).tolist(),
                                  np.degrees(arrays["q_max"]).round(2).tolist()],
                           fix=f"stay within {np.degrees(spec.q_min).round(2).tolist()} .. "
                               f"{np.degrees(spec.q_max).round(2).tolist()} deg")
    if np.any(arrays["q_min"] > arrays["q_max"]):
        raise StationError("q_min above q_max", key=f"{key}.q_min", value=arrays["q_min"].tolist(),
                           fix="swap or correct the limits")
    for field in ("qd_max", "qdd_max"):
        if np.any(arrays[field] <= 0):
            raise StationError(f"{field} must be positive", key=f"{key}.{field}",
                               value=arrays[field].tolist(), fix="give positive values")
    home = arrays["q_home"]
    if np.any(home < arrays["q_min"] - tol) or np.any(home > arrays["q_max"] + tol):
        raise StationError("home configuration outside the joint limits", key=f"{key}.home",
                           value=np.degrees(arrays["q_home"]).round(2).tolist(),
                           fix="move the home inside q_min..q_max")
    tool = setup.tool
    T_ft = np.eye(4) if tool is None else tool.T_flange_tcp
    return RobotModel(name=setup.name, model_name=spec.name, opw=spec.opw, q_min=arrays["q_min"],
                      q_max=arrays["q_max"], qd_max=arrays["qd_max"], qdd_max=arrays["qdd_max"],
                      q_home=arrays["q_home"], T_world_base=setup.T_world_base, T_flange_tcp=T_ft,
                      tool=tool, spec=spec)
