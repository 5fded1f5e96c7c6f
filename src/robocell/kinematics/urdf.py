"""URDF robots: a serial six-axis arm loaded through Pinocchio, with its collision geometry.

The arm's joint chain (fixed joints merged by Pinocchio) becomes the same compiled chain as the
catalog robots: M_j = Pinocchio's joint placement, axis_j = the joint axis, and the flange frame is
the first of `tool0`, `flange`, `link_6`, `link6` attached to the sixth joint (else the sixth
joint's frame). The base frame is the URDF root link.

Collision geometry (`<collision>` elements: box, cylinder, sphere, capsule, or meshes STL/OBJ/DAE
loaded by Pinocchio/coal; `package://` resolved against the folders above the URDF) is kept
exactly (`model.urdf.meshes`: vertices in the link frames) and also bounded by capsules
(`robocell.kinematics.capsules`), so the capsule-based checks work unchanged. A link without
collision geometry gets a capsule along its chain segment (radius 5 % of the arm length).

IK: when the URDF's joint chain is one of the catalog robots (same joint zeros and directions, the
same flange kinematics up to a constant flange rotation: `match_catalog`, e.g. the ROS-Industrial
URDF of a catalog arm with its meshes), the model keeps the URDF's links and meshes but uses that
robot's analytic OPW IK, and its flange frame becomes the catalog flange (ROS-I `tool0`).
Any other arm with an ortho-parallel base and a spherical wrist gets OPW parameters read off its
joint axes (`fit_opw`, verified by FK) and the same analytic IK. Only other structures use the
numerical IK (`robocell.kinematics.numeric_ik`): damped least squares from many seeds, which can
miss branches.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pinocchio as pin

from robocell.errors import StationError
from robocell.kinematics.capsules import Capsule, _shape_capsule

FLANGE_FRAMES = ("tool0", "flange", "link_6", "link6")
ACCEL_TIME = 0.5     # s, the catalog's rule for unpublished maximum accelerations


@dataclass(frozen=True, eq=False)
class UrdfInfo:
    path: str
    pin_model: pin.Model                 # as loaded from the URDF (root = base frame)
    geom_model: object | None            # pin.GeometryModel of the collision geometry
    flange_frame: str
    joint_names: tuple[str, ...]
    meshes: tuple                        # (link, vertices (n,3) in the link frame, faces (m,3))
    catalog_match: str | None = None     # catalog robot with the same kinematics (analytic IK)
    opw_fitted: bool = False             # OPW parameters read off the chain (analytic IK)


def _err(msg, path, key=None, value=None, fix=None):
    return StationError(msg, file=str(path), key=key, value=value, fix=fix)


def load_urdf_chain(path):
    """(pin_model, M (6,4,4), axes (6,3), T_6_flange (4,4), flange frame name)."""
    path = Path(path)
    if not path.is_file():
        raise _err("URDF file not found", path, key="model", value=str(path),
                   fix="give the path of an existing .urdf file (relative to the station file)")
    try:
        model = pin.buildModelFromUrdf(str(path))
    except Exception as exc:  # Pinocchio raises RuntimeError / ValueError with its own text
        raise _err(f"cannot read the URDF: {exc}", path, fix="check the XML") from None
    names = [model.names[j] for j in range(1, model.njoints)]
    kinds = [model.joints[j].shortname() for j in range(1, model.njoints)]
    ok_kinds = {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned"}
    if model.njoints != 7 or model.nq != 6 or any(k not in ok_kinds for k in kinds):
        raise _err("robocell needs a serial arm with exactly 6 revolute joints (with limits)",
                   path, key="joints", value=dict(zip(names, kinds)),
                   fix="give the arm's six joints type=\"revolute\" with <limit>; fix the others")
    if any(model.parents[j] != j - 1 for j in range(1, 7)):
        raise _err("the six joints are not one serial chain", path, key="joints", value=names,
                   fix="each joint's parent link must be the previous joint's child link")
    M = np.array([model.jointPlacements[j].homogeneous for j in range(1, 7)])
    axes = np.zeros((6, 3))
    data = model.createData()
    for j in range(6):
        q = np.zeros(6)
        q[j] = 0.5
        pin.forwardKinematics(model, data, q)
        R_rel = model.jointPlacements[j + 1].rotation.T @ data.liMi[j + 1].rotation
        w = pin.log3(R_rel) / 0.5
        axes[j] = w / np.linalg.norm(w)
    flange, T6f = None, np.eye(4)
    for fname in FLANGE_FRAMES:
        if model.existFrame(fname):
            f = model.frames[model.getFrameId(fname)]
            if f.parentJoint == 6:
                flange, T6f = fname, f.placement.homogeneous
                break
    return model, M, axes, T6f, flange or model.names[6]


def urdf_defaults(path) -> dict:
    """Joint limits, speeds (URDF), accelerations (qd_max / 0.5 s) and home (zeros clipped)."""
    model = load_urdf_chain(path)[0]
    q_min, q_max = np.array(model.lowerPositionLimit), np.array(model.upperPositionLimit)
    qd = np.array(model.velocityLimit)
    if np.any(qd <= 0):
        raise _err("a joint has no positive velocity limit", path, key="limit velocity",
                   value=qd.tolist(), fix="give <limit velocity=...> for every arm joint")
    return {"q_min": q_min, "q_max": q_max, "qd_max": qd, "qdd_max": qd / ACCEL_TIME,
            "q_home": np.clip(np.zeros(6), q_min, q_max)}


def _package_dirs(path: Path) -> list[str]:
    dirs = [str(p) for p in [path.parent, *path.parents][:4]]
    extra = os.environ.get("ROS_PACKAGE_PATH", "")
    return dirs + [d for d in extra.split(os.pathsep) if d]


def _geometry_capsules(model, path: Path):
    """Capsules and exact meshes of the URDF's collision geometry, per link (0 = base)."""
    try:
        geom = pin.buildGeomFromUrdf(model, str(path), pin.GeometryType.COLLISION,
                                     package_dirs=_package_dirs(path))
    except Exception as exc:
        raise _err(f"cannot load the collision geometry: {exc}", path, key="collision",
                   fix="check the mesh file names (package:// paths resolve against the folders "
                       "above the URDF and ROS_PACKAGE_PATH)") from None
    import coal
    caps, meshes = [], []
    for go in geom.geometryObjects:
        link = int(go.parentJoint)
        T = go.placement.homogeneous
        g = go.geometry
        if isinstance(g, coal.Box):
            shape = SimpleNamespace(kind="box", size=tuple(2 * g.halfSide), name=go.name, T=T)
        elif isinstance(g, coal.Cylinder):
            shape = SimpleNamespace(kind="cylinder", radius=g.radius, length=2 * g.halfLength,
                                    name=go.name, T=T)
        elif isinstance(g, coal.Capsule):
            shape = SimpleNamespace(kind="capsule", radius=g.radius, length=2 * g.halfLength,
                                    name=go.name, T=T)
        elif isinstance(g, coal.Sphere):
            shape = SimpleNamespace(kind="sphere", radius=g.radius, name=go.name, T=T)
        else:
            V, F = _mesh_arrays(go, path)
            shape = SimpleNamespace(kind="mesh", vertices=V, name=go.name, T=T)
            meshes.append((link, V @ T[:3, :3].T + T[:3, 3], F))
        c = _shape_capsule(shape, link)
        caps.append(Capsule(link, c.p0, c.p1, c.radius, f"urdf:{go.name}"))
    return caps, tuple(meshes), geom


def _mesh_arrays(go, path: Path):
    """Vertices (scaled, in the geometry frame) and faces of a mesh collision object."""
    mesh_path = getattr(go, "meshPath", "")
    scale = np.asarray(getattr(go, "meshScale", np.ones(3)), float)
    if mesh_path and Path(mesh_path).is_file():
        import trimesh
        m = trimesh.load(mesh_path, force="mesh")
        return np.asarray(m.vertices, float) * scale, np.asarray(m.faces, np.int64)
    g = go.geometry
    if hasattr(g, "num_vertices") and g.num_vertices > 0:
        V = np.array([g.vertex(i) for i in range(g.num_vertices)], float)
        return V, np.zeros((0, 3), np.int64)
    raise _err("unsupported collision geometry", path, key=f"collision {go.name}",
               value=type(g).__name__, fix="use box, cylinder, sphere, capsule or a mesh file")


def match_catalog(M, axes, T6f, q_min, q_max, num: int = 12, tol: float = 1e-9):
    """(spec, R_off) of the catalog robot whose flange kinematics equal this chain's, or None.

    Checked at q = 0 and `num` random configurations within the limits:
    T_chain_flange(q) @ T_off == T_catalog_flange(q) with a constant T_off that is a pure
    rotation (flange axes convention) -- joint zeros, directions and all lengths must agree."""
    from robocell.kinematics.opw import chain_poses, opw_fk
    from robocell.robots import catalog
    rng = np.random.default_rng(0)
    lo, hi = np.maximum(q_min, -np.pi), np.minimum(q_max, np.pi)
    Q = rng.uniform(lo, hi, (num, 6))
    F0 = chain_poses(M, axes, np.zeros(6))[5] @ T6f
    for spec in catalog.load_catalog().values():
        T_off = np.linalg.inv(F0) @ opw_fk(spec.opw, np.zeros(6))
        if np.linalg.norm(T_off[:3, 3]) > tol:
            continue
        if all(np.abs(chain_poses(M, axes, q)[5] @ T6f @ T_off - opw_fk(spec.opw, q)).max() <= tol
               for q in Q):
            return spec, T_off[:3, :3]
    return None


def build_urdf_model(setup):
    """RobotModel of a RobotSetup whose model is a URDF file (`setup.urdf_path` or
    `setup.model`)."""
    from robocell.kinematics.model import RobotModel
    path = Path(setup.urdf_path or setup.model)
    model, M, axes, T6f, flange = load_urdf_chain(path)
    caps, meshes, geom = _geometry_capsules(model, path)
    lengths = np.linalg.norm(M[1:, :3, 3], axis=1)
    radius = 0.05 * float(lengths.sum() + np.linalg.norm(T6f[:3, 3]))
    have = {c.link for c in caps}
    for L in range(1, 7):
        if L in have:
            continue
        nxt = M[L, :3, 3] if L < 6 else T6f[:3, 3]
        caps.append(Capsule(L, np.zeros(3), np.array(nxt, float), radius, f"chain:link_{L}"))
    q_min, q_max = np.asarray(setup.q_min, float), np.asarray(setup.q_max, float)
    lo, hi = np.array(model.lowerPositionLimit), np.array(model.upperPositionLimit)
    if np.any(q_min < lo - 1e-6) or np.any(q_max > hi + 1e-6):
        raise _err("joint limits exceed the URDF's", path, key=f"robots.{setup.name}.q_min/q_max",
                   value=[q_min.round(4).tolist(), q_max.round(4).tolist()],
                   fix=f"stay within {lo.round(4).tolist()} .. {hi.round(4).tolist()} rad")
    tool = setup.tool
    opw, spec, fitted = None, None, None
    match = match_catalog(M, axes, T6f, lo, hi)
    if match is not None:
        spec, R_off = match
        opw = spec.opw
    else:
        fitted = fit_opw(M, axes, T6f, lo, hi)
        if fitted is not None:
            opw, R_off = fitted
    if opw is not None and np.abs(R_off - np.eye(3)).max() > 1e-12:
        T6f = T6f.copy()
        T6f[:3, :3] = T6f[:3, :3] @ R_off          # flange frame = the OPW flange (z out)
    info = UrdfInfo(path=str(path), pin_model=model, geom_model=geom, flange_frame=flange,
                    joint_names=tuple(model.names[j] for j in range(1, 7)), meshes=meshes,
                    catalog_match=spec.name if spec is not None else None,
                    opw_fitted=fitted is not None)
    return RobotModel(name=setup.name, model_name=path.stem, opw=opw, spec=spec,
                      q_min=q_min, q_max=q_max,
                      qd_max=setup.qd_max, qdd_max=setup.qdd_max, q_home=setup.q_home,
                      T_world_base=setup.T_world_base,
                      T_flange_tcp=np.eye(4) if tool is None else tool.T_flange_tcp,
                      chain=(M, axes, T6f), link_capsules=caps, tool=tool, urdf=info)


def fit_opw(M, axes, T6f, q_min, q_max, tol: float = 1e-9, num: int = 12):
    """OPW parameters of a URDF chain with an ortho-parallel base and a spherical wrist, or None.

    Read off the joint axes at q = 0 (base frame): axis 1 must be the base z axis, axes 2 and 3
    parallel and perpendicular to it, axis 4 perpendicular to axis 3, axes 4, 5, 6 through one
    point (the wrist centre) with 4 _|_ 5 _|_ 6, and the flange on axis 6. The offsets put the
    paper zero (arm straight up) where the URDF's zero is; signs follow the URDF axes. Returns
    (OPWParameters, R_off) with T_chain_flange(q) @ R_off == T_opw_flange(q), verified at q = 0
    and `num` random configurations (else None).
    """
    from robocell.kinematics.opw import OPWParameters, chain_poses, opw_fk
    P = chain_poses(M, axes, np.zeros(6))
    d = np.array([P[j, :3, :3] @ axes[j] for j in range(6)])
    o = P[:, :3, 3]
    F0 = P[5] @ T6f
    z = np.array([0.0, 0.0, 1.0])
    par = lambda u, v: np.linalg.norm(np.cross(u, v)) < 1e-9          # noqa: E731
    perp = lambda u, v: abs(float(np.dot(u, v))) < 1e-9               # noqa: E731
    if not (par(d[0], z) and np.linalg.norm(o[0][:2]) < tol and perp(d[1], z) and par(d[1], d[2])
            and perp(d[3], d[2]) and perp(d[3], d[4]) and perp(d[4], d[5])):
        return None
    # wrist centre: closest point of axes 4 and 5; axis 6 must pass through it
    A = np.array([d[3], -d[4]]).T
    t = np.linalg.lstsq(A, o[4] - o[3], rcond=None)[0]
    W = o[3] + t[0] * d[3]
    for j in (3, 4, 5):
        r = W - o[j]
        if np.linalg.norm(r - np.dot(r, d[j]) * d[j]) > tol:
            return None
    s1 = 1 if d[0] @ z > 0 else -1
    # J2 axis: foot of the common perpendicular with the z axis gives a1 and c1
    t2 = -np.dot(o[1][:2], d[1][:2]) / np.dot(d[1][:2], d[1][:2])
    F2 = o[1] + t2 * d[1]
    a1 = float(np.linalg.norm(F2[:2]))
    if a1 > tol:
        x1 = np.array([F2[0], F2[1], 0.0]) / a1
        y1 = np.cross(z, x1)
    else:
        a1, y1 = 0.0, d[1].copy()
        x1 = np.cross(y1, z)
    s2 = 1 if d[1] @ y1 > 0 else -1
    s3 = 1 if d[2] @ y1 > 0 else -1
    c1 = float(F2[2])
    plane = lambda p: np.array([p @ x1, p @ y1, p[2]])               # noqa: E731
    J3 = plane(o[2])
    Wp = plane(W)
    th2 = np.arctan2(J3[0] - a1, J3[2] - c1)
    c2 = float(np.hypot(J3[0] - a1, J3[2] - c1))
    u = plane(d[3])
    if (Wp - J3)[[0, 2]] @ u[[0, 2]] < 0:
        u = -u
    th23 = np.arctan2(u[0], u[2])
    fx = np.array([np.cos(th23), 0.0, -np.sin(th23)])
    c3 = float((Wp - J3)[[0, 2]] @ u[[0, 2]])
    a2 = float((Wp - J3) @ fx)
    b = float(Wp[1])
    s4 = 1 if plane(d[3]) @ u > 0 else -1
    # wrist angles from the axis directions in the forearm frame (X, Y, Z) = (fx, y, u)
    Y = np.array([0.0, 1.0, 0.0])
    d5 = plane(d[4])
    th4 = np.arctan2(-(d5 @ fx), d5 @ Y)
    X5 = np.cos(th4) * fx + np.sin(th4) * Y
    d6 = plane(d[5])
    flange_dist = float(plane(F0[:3, 3] - W) @ d6)
    s6 = 1
    # axis 6 points out of the flange; with the flange on the wrist centre (c4 = 0), use the
    # flange frame's z axis to tell which way is out
    if flange_dist < -tol or (abs(flange_dist) <= tol and plane(F0[:3, 2]) @ d6 < 0):
        d6, s6, flange_dist = -d6, -1, abs(flange_dist)
    th5 = np.arctan2(d6 @ X5, d6 @ u)
    c4 = flange_dist
    theta0 = np.array([np.arctan2(x1[1], x1[0]), th2, th23 - th2, th4, th5, 0.0])
    signs = (s1, s2, s3, s4, 1, s6)
    p = OPWParameters(a1, a2, b, c1, c2, c3, c4, offsets=tuple(float(v) for v in -theta0),
                      signs=signs)
    R0 = opw_fk(p, np.zeros(6))[:3, :3]
    R_off = F0[:3, :3].T @ R0
    # choose theta6 so that the flange x axes agree when the URDF flange z is along axis 6
    if abs(R_off[2, 2] - 1.0) < 1e-9:
        ang = np.arctan2(R_off[1, 0], R_off[0, 0])
        p = OPWParameters(a1, a2, b, c1, c2, c3, c4,
                          offsets=tuple(float(v) for v in -theta0[:5]) + (float(ang) * s6,),
                          signs=signs)
        R_off = F0[:3, :3].T @ opw_fk(p, np.zeros(6))[:3, :3]
    T_off = np.eye(4)
    T_off[:3, :3] = R_off
    rng = np.random.default_rng(1)
    lo, hi = np.maximum(q_min, -np.pi), np.minimum(q_max, np.pi)
    for q in [np.zeros(6), *rng.uniform(lo, hi, (num, 6))]:
        if np.abs(chain_poses(M, axes, q)[5] @ T6f @ T_off - opw_fk(p, q)).max() > tol:
            return None
    return p, R_off
