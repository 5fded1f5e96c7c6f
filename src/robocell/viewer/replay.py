"""What the viewer shows at a time t, computed without any browser: robot configurations from the
plan's trajectories, who waits for what, who holds which zone, and the shared volumes of the zones.

    replay = Replay(plan, station)
    q = replay.q("R1", 3.2)                 # linear interpolation of plan["robots"][i]["trajectory"]
    replay.state(3.2)                       # {robot: "moving S01 → S02" | "waits for SIG03 ..." ...}
    replay.capsules("R1", 3.2)              # (a, b, r) in the world frame
    volumes = shared_volumes(replay)        # one voxel set per zone: where both robots' swept volumes meet
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from robocell.report.arm import capsule_function


@dataclass(frozen=True)
class SharedVolume:
    zone: int              # index in plan["zones"]
    a: str
    b: str
    centers: np.ndarray    # (k, 3) centres of the voxels inside both swept volumes
    voxel: float           # voxel edge (m)


class Replay:
    def __init__(self, plan: dict, station=None):
        self.plan = plan
        self.station = station
        self.names = [r["name"] for r in plan["robots"]]
        self.robots = {r["name"]: r for r in plan["robots"]}
        self._traj = {r["name"]: np.asarray(r["trajectory"], dtype=float) for r in plan["robots"]}
        self._capsules, self.geometry = capsule_function(station)
        ends = [t[-1, 0] for t in self._traj.values() if len(t)]
        self.duration = float(plan.get("cycle_time") or (max(ends) if ends else 0.0))
        self._sps = {sp["signal"]: sp for sp in plan.get("sync_points", [])}

    def q(self, name: str, t: float) -> np.ndarray:
        traj = self._traj[name]
        if len(traj) == 0:
            return np.asarray(self.robots[name].get("home"), dtype=float)
        return np.array([np.interp(t, traj[:, 0], traj[:, 1 + j]) for j in range(traj.shape[1] - 1)])

    def capsules(self, name: str, t: float):
        return self._capsules(name, self.q(name, t))

    def capsules_at(self, name: str, q):
        return self._capsules(name, np.asarray(q, dtype=float))

    def wait(self, name: str, t: float) -> dict | None:
        """The wait the robot is in at time t (a plan["robots"][i]["waits"] entry), or None."""
        for w in self.robots[name].get("waits", []):
            if w["start"] <= t < w["start"] + w["duration"]:
                return w
        return None

    def segment(self, name: str, t: float) -> int | None:
        for k, s in enumerate(self.robots[name]["segments"]):
            if s["start"] <= t < s["start"] + s["duration"]:
                return k
        return None

    def zones_held(self, t: float) -> dict[int, str]:
        """zone index -> robot inside it at time t (from entering its first to leaving its last segment)."""
        held = {}
        for zi, z in enumerate(self.plan.get("zones", [])):
            for side in ("a", "b"):
                r = self.robots[z[side]]
                f, l = z[side + "_segments"]
                t0 = r["segments"][f]["start"]
                t1 = r["segments"][l]["start"] + r["segments"][l]["duration"]
                if t0 <= t < t1:
                    held[zi] = z[side]
        return held

    def state(self, t: float) -> dict[str, str]:
        """A one-line description per robot of what it does at time t."""
        out = {}
        held = self.zones_held(t)
        for name in self.names:
            r = self.robots[name]
            w = self.wait(name, t)
            if w is not None:
                sigs = [e["signal"] for e in r.get("sync", []) if e["kind"] == "wait"
                        and e["segment"] == w["before_segment"]]
                why = []
                for s in sigs:
                    sp = self._sps.get(s, {})
                    zs = [f"Z{z + 1}" + (f" held by {held[z]}" if z in held else "") for z in sp.get("zones", [])]
                    if len(zs) > 6:   # the held ones first, then a count
                        zs = sorted(zs, key=lambda x: "held" not in x)
                        zs = zs[:4] + [f"... {len(zs)} zones"]
                    why.append(f"{s} from {sp.get('set_by', '?')} ({', '.join(zs)})")
                out[name] = "WAITS for " + ("; ".join(why) if why else "its start time")
                continue
            k = self.segment(name, t)
            if k is None:
                out[name] = "done (home)" if t >= self.duration - 1e-9 or t > 0 else "at home"
                continue
            s = r["segments"][k]
            out[name] = (f"process {s.get('task')}" if s["kind"] == "process"
                         else f"moving (segment {k})")
        return out


def _point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(n, m) distances from points p (n,3) to segments a-b (m,3)."""
    d = b - a
    L = np.maximum(np.sum(d * d, axis=1), 1e-12)
    u = np.clip(((p[:, None, :] - a[None]) * d[None]).sum(-1) / L[None], 0.0, 1.0)
    closest = a[None] + u[..., None] * d[None]
    return np.linalg.norm(p[:, None, :] - closest, axis=-1)


def _swept(replay: Replay, name: str, first: int, last: int, per_motion: int = 8):
    a, b, r = [], [], []
    for s in replay.robots[name]["segments"][first:last + 1]:
        q0, q1 = np.asarray(s["q_start"], float), np.asarray(s["q_end"], float)
        n = per_motion if s["kind"] == "motion" else 1
        for u in np.linspace(0, 1, n):
            ca, cb, cr = replay.capsules_at(name, q0 + u * (q1 - q0))
            a.append(ca)
            b.append(cb)
            r.append(cr)
    return np.concatenate(a), np.concatenate(b), np.concatenate(r)


def shared_volumes(replay: Replay, voxel: float = 0.08, max_voxels: int = 20_000,
                   time_budget: float | None = None) -> list[SharedVolume]:
    """For each zone, the voxels inside both robots' volumes swept over the zone's segments: the
    space the two robots share, which is why one of them must wait (thesis Paper A, Fig. 3.1).
    With `time_budget` (s), stops after the zone that exceeds it (the list is then shorter than
    plan["zones"])."""
    start = time.monotonic()
    out = []
    for zi, z in enumerate(replay.plan.get("zones", [])):
        A = _swept(replay, z["a"], *z["a_segments"])
        B = _swept(replay, z["b"], *z["b_segments"])

        def bounds(c):
            lo = np.minimum(c[0], c[1]) - c[2][:, None]
            hi = np.maximum(c[0], c[1]) + c[2][:, None]
            return lo.min(0), hi.max(0)
        (la, ha), (lb, hb) = bounds(A), bounds(B)
        lo, hi = np.maximum(la, lb), np.minimum(ha, hb)
        if np.any(hi <= lo):
            out.append(SharedVolume(zi, z["a"], z["b"], np.zeros((0, 3)), voxel))
            continue
        step = voxel
        while np.prod(np.ceil((hi - lo) / step)) > max_voxels:
            step *= 1.25
        axes = [np.arange(l + step / 2, h, step) for l, h in zip(lo, hi)]
        grid = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
        for a, b, r in (A, B):          # keep the voxels inside A's swept volume, then inside B's
            hit = np.zeros(len(grid), dtype=bool)
            for chunk in range(0, len(a), 32):
                todo = ~hit
                if not todo.any():
                    break
                d = _point_segment_distance(grid[todo], a[chunk:chunk + 32], b[chunk:chunk + 32])
                hit[todo] = np.any(d <= r[chunk:chunk + 32][None, :] + step / 2, axis=1)
            grid = grid[hit]
        out.append(SharedVolume(zi, z["a"], z["b"], grid, step))
        if time_budget is not None and time.monotonic() - start > time_budget:
            break
    return out
