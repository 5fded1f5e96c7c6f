"""Plots of a plan (plan.json layout, docs/contracts.md) as matplotlib figures.

Every function takes the plan dict and returns a `matplotlib.figure.Figure` (usable in a
notebook, saved by the report as SVG). They never call `plt.show()` and never use pyplot's global
state, so they are safe in a headless process.

    plot_gantt(plan)                         one row per robot: motion, process, wait, sync delay,
                                             zone holdings, signals
    plot_pair_diagram(plan, "R1", "R2")      coordination diagram of two robots
    plot_gcd_3d(plan, ["R1", "R2", "R3"])    generalized coordination diagram of three robots
    plot_station(plan, station)              the cell from above and from the side, tasks and
                                             sequences coloured by robot
    plot_robustness(plan)                    cycle-time distributions, fixed order vs FIFO
"""
from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Patch, Polygon, Rectangle

MOTION_ALPHA = 0.45
WAIT_COLOR = "#d62728"
DELAY_COLOR = "#000000"
ZONE_COLORS = ["#9467bd", "#8c564b", "#e377c2", "#17becf", "#bcbd22", "#7f7f7f", "#ff7f0e", "#1f77b4"]
MAX_ZONE_LANES_ZONES = 16     # more zones: the Gantt chart merges the holdings per robot
MAX_SIGNAL_LABELS = 20        # more signals: arrows without names
MAX_ZONE_LABELS = 8           # more zones in a pair diagram: short labels
ROBOT_COLORS = ["#1f77b4", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf", "#bcbd22"]


def robot_colors(plan: dict) -> dict[str, str]:
    """A colour per robot name, in the order of plan["robots"] (the same in every plot)."""
    return {r["name"]: ROBOT_COLORS[i % len(ROBOT_COLORS)] for i, r in enumerate(plan["robots"])}


def _robot(plan, name) -> dict:
    for r in plan["robots"]:
        if r["name"] == name:
            return r
    raise KeyError(f"robot {name!r} not in plan (robots: {[r['name'] for r in plan['robots']]})")


def segment_end(robot: dict, k: int) -> float:
    s = robot["segments"][k]
    return s["start"] + s["duration"]


def path_axis(robot: dict) -> np.ndarray:
    """Boundaries of a robot's segments on its coordination-diagram axis: cumulative nominal
    durations (s), waits excluded. Segment k spans [axis[k], axis[k+1]]."""
    return np.concatenate([[0.0], np.cumsum([s["duration"] for s in robot["segments"]])])


def path_progress(robot: dict, t: np.ndarray) -> np.ndarray:
    """Where a robot is on its own program at times t (s on its diagram axis): grows with time during
    segments, stays constant while the robot waits."""
    axis = path_axis(robot)
    t = np.asarray(t, dtype=float)
    out = np.zeros_like(t)
    for k, s in enumerate(robot["segments"]):
        u = np.clip((t - s["start"]) / max(s["duration"], 1e-12), 0.0, 1.0)
        out = np.where(t >= s["start"], axis[k] + u * s["duration"], out)
    return out


def schedule_path(plan: dict, names: list[str]) -> np.ndarray:
    """The executed schedule as a path in the coordination space of `names`: (k, len(names))."""
    robots = [_robot(plan, n) for n in names]
    times = {0.0, float(plan.get("cycle_time") or 0.0)}
    for r in robots:
        for s in r["segments"]:
            times.update((s["start"], s["start"] + s["duration"]))
    t = np.array(sorted(times))
    return np.stack([path_progress(r, t) for r in robots], axis=1)


# --------------------------------------------------------------------------------------- Gantt

def plot_gantt(plan: dict, *, width: float = 11.0) -> Figure:
    """Gantt chart: one row per robot with its motions (light), processes (solid, task names),
    waits (red hatched) and synchronization delays (black); below each row, the zones the robot
    holds (from entering the first to leaving the last segment of the zone); arrows for the
    signals from the robot that sets them to the robot that waits for them."""
    colors = robot_colors(plan)
    names = [r["name"] for r in plan["robots"]]
    delay = float((plan.get("sync") or {}).get("delay_per_point") or 0.0)
    fig = Figure(figsize=(width, 1.0 + 1.1 * len(names)), layout="constrained")
    ax = fig.add_subplot()
    row = {n: len(names) - 1 - i for i, n in enumerate(names)}   # first robot on top
    span = float(plan.get("cycle_time") or max((s["start"] + s["duration"] for r in plan["robots"]
                                                for s in r["segments"]), default=1.0))
    label_min = span * 0.35 / width          # a task name fits in a bar of about 0.35 inch
    h = 0.42
    for r in plan["robots"]:
        y = row[r["name"]]
        c = colors[r["name"]]
        for s in r["segments"]:
            if s["kind"] == "process":
                ax.barh(y + 0.12, s["duration"], left=s["start"], height=h, color=c, edgecolor="k", lw=0.4)
                if s.get("task") and s["duration"] > label_min:
                    ax.text(s["start"] + s["duration"] / 2, y + 0.12, s["task"], ha="center",
                            va="center", fontsize=6.5, color="white")
            else:
                ax.barh(y + 0.12, s["duration"], left=s["start"], height=h, color=c,
                        alpha=MOTION_ALPHA, edgecolor=c, lw=0.4)
        waits = {w["before_segment"]: w for w in r.get("waits", [])}
        checks = {e["segment"] for e in r.get("sync", []) if e["kind"] == "wait"}
        for w in r.get("waits", []):
            d = delay if w["before_segment"] in checks else 0.0
            pure = max(0.0, w["duration"] - d)
            if pure > 0:
                ax.barh(y + 0.12, pure, left=w["start"], height=h, color="white",
                        edgecolor=WAIT_COLOR, hatch="////", lw=0.6)
        for k in checks:
            if delay <= 0 or k >= len(r["segments"]):
                continue
            start = r["segments"][k]["start"]
            gap = waits[k]["duration"] if k in waits else 0.0
            d = min(delay, gap) if gap > 0 else delay
            # a delay with no wait gap is drawn on top of the previous segment's end
            ax.barh(y + 0.12, d, left=start - d, height=h * 0.5, color=DELAY_COLOR)
        # zone holdings below the row: one lane per overlapping zone (few zones), or the merged
        # time inside any zone (many zones; the zone table lists them)
        holds = []
        for zi, z in enumerate(plan.get("zones", [])):
            for side in ("a", "b"):
                if z[side] == r["name"]:
                    f, l = z[side + "_segments"]
                    holds.append((r["segments"][f]["start"], segment_end(r, l), zi))
        if len(plan.get("zones", [])) > MAX_ZONE_LANES_ZONES:
            merged: list[list[float]] = []
            for t0, t1, _ in sorted(holds):
                if merged and t0 <= merged[-1][1] + 1e-9:
                    merged[-1][1] = max(merged[-1][1], t1)
                else:
                    merged.append([t0, t1])
            for t0, t1 in merged:
                ax.plot([t0, t1], [y - 0.16] * 2, color=ZONE_COLORS[0], lw=3, solid_capstyle="butt")
            continue
        lanes: list[float] = []
        zone_labels = LabelPlacer(ax, dx=span * 0.3 / width, dy=0.1, tries=0)
        for t0, t1, zi in holds:
            lane = next((i for i, end in enumerate(lanes) if end <= t0 + 1e-9), None)
            if lane is None:
                lanes.append(t1)
                lane = len(lanes) - 1
            lanes[lane] = t1
            yz = y - 0.16 - 0.1 * min(lane, 3)
            ax.plot([t0, t1], [yz, yz], color=ZONE_COLORS[zi % len(ZONE_COLORS)], lw=3,
                    solid_capstyle="butt")
            zone_labels.text(t0, yz - 0.01, f"Z{zi + 1}", fontsize=5.5, va="top", ha="left")
    for sp in plan.get("sync_points", []):
        try:
            a, b = _robot(plan, sp["set_by"]), _robot(plan, sp["waited_by"])
            t0 = segment_end(a, sp["after_segment"])
            t1 = b["segments"][sp["before_segment"]]["start"]
        except (KeyError, IndexError):
            continue
        ax.annotate("", xy=(t1, row[b["name"]] + 0.12 + h / 2), xytext=(t0, row[a["name"]] + 0.12 - h / 2),
                    arrowprops=dict(arrowstyle="->", color="0.25", lw=0.8, shrinkA=0, shrinkB=0))
        if len(plan.get("sync_points", [])) <= MAX_SIGNAL_LABELS:
            ax.text(t0, row[a["name"]] + 0.12 - h / 2 - 0.02, sp["signal"], fontsize=6, color="0.2",
                    ha="right", va="top")
    ct = plan.get("cycle_time")
    if ct:
        ax.axvline(ct, color="k", ls="--", lw=0.8)
        ax.text(ct, len(names) - 0.35, f" cycle time {ct:.2f} s", fontsize=8, va="bottom")
    ax.set_yticks([row[n] for n in names], names)
    ax.set_ylim(-0.75, len(names) - 0.3)
    ax.set_xlabel("time from cycle start (s)")
    ax.set_title("Gantt chart per robot")
    ax.grid(axis="x", alpha=0.3)
    handles = [Patch(color="0.5", alpha=MOTION_ALPHA, label="motion"), Patch(color="0.3", label="process"),
               Patch(facecolor="white", edgecolor=WAIT_COLOR, hatch="////", label="wait"),
               Patch(color=DELAY_COLOR, label=f"sync delay ({delay:g} s)"),
               Patch(color=ZONE_COLORS[0], label="zone held (Z#)" if len(plan.get("zones", [])) <=
                     MAX_ZONE_LANES_ZONES else "inside a zone")]
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.18), ncol=5, fontsize=8,
              frameon=False)
    return fig


# ------------------------------------------------------------------------ coordination diagrams

def pair_cells(plan: dict, a: str, b: str) -> np.ndarray:
    """(len(a segments), len(b segments)) int array: 0 = not checked, 1 = free, 2 = colliding."""
    ra, rb = _robot(plan, a), _robot(plan, b)
    grid = np.zeros((len(ra["segments"]), len(rb["segments"])), dtype=int)
    for pair in (plan.get("coordination") or {}).get("pairs", []):
        if {pair["a"], pair["b"]} != {a, b}:
            continue
        swap = pair["a"] != a
        for i, j, hit in pair["cells"]:
            if swap:
                i, j = j, i
            if i < grid.shape[0] and j < grid.shape[1]:
                grid[i, j] = 2 if hit else 1
    return grid


def _zone_box(plan, zi, a, b):
    """(x0, x1, y0, y1) of zone zi on the (a, b) diagram, or None if it is not between a and b."""
    z = plan["zones"][zi]
    if {z["a"], z["b"]} != {a, b}:
        return None
    sa = z["a_segments"] if z["a"] == a else z["b_segments"]
    sb = z["b_segments"] if z["a"] == a else z["a_segments"]
    xa, xb = path_axis(_robot(plan, a)), path_axis(_robot(plan, b))
    return xa[sa[0]], xa[sa[1] + 1], xb[sb[0]], xb[sb[1] + 1]


class LabelPlacer:
    """Places text labels so that they do not overlap: a label closer than (dx, dy) in data units
    to one already placed moves down a step, up to `tries` steps, else it is left out (the zone's
    colour still shows it; the report's zone table lists every zone)."""

    def __init__(self, ax, dx: float, dy: float, tries: int = 4):
        self.ax, self.dx, self.dy, self.tries, self.placed = ax, dx, dy, tries, []

    def text(self, x: float, y: float, label: str, **kw) -> bool:
        for k in range(self.tries + 1):
            yk = y - k * self.dy
            if all(abs(x - px) >= self.dx or abs(yk - py) >= self.dy for px, py in self.placed):
                self.placed.append((x, yk))
                self.ax.text(x, yk, label, **kw)
                return True
        return False


def plot_pair_diagram(plan: dict, a: str, b: str, *, ax=None, size: float = 6.0) -> Figure:
    """Coordination diagram of robots a (x axis) and b (y axis).

    Each axis is a robot's program laid out by its nominal segment durations (waits excluded); grid
    lines are the via-points where a robot may stop. Cells are segment pairs: green = checked
    free, red = colliding, white = not checked (lazy). Outlined rectangles are the zones with the
    robot that enters first; the black line is the executed schedule (horizontal: b waits,
    vertical: a waits); diamonds mark the synchronization points (the corner that the signal
    protects: the waiting robot may pass its via-point only after the other passed its own)."""
    from matplotlib.colors import ListedColormap

    if ax is None:
        fig = Figure(figsize=(size, size), layout="constrained")
        ax = fig.add_subplot()
    else:
        fig = ax.figure
    ra, rb = _robot(plan, a), _robot(plan, b)
    xa, xb = path_axis(ra), path_axis(rb)
    grid = pair_cells(plan, a, b)
    cmap = ListedColormap(["#ffffff", "#d9efd3", "#e04848"])
    big = grid.size > 2500                  # many cells: embed the mesh as an image (smaller SVG)
    ax.pcolormesh(xa, xb, grid.T, cmap=cmap, vmin=0, vmax=2, edgecolors="none" if big else "0.85",
                  linewidth=0.3, rasterized=big)
    for x, s in zip(xa[:-1], ra["segments"]):
        if s["kind"] == "process":
            ax.axvspan(x, x + s["duration"], ymin=0, ymax=0.012, color="k")
    for y, s in zip(xb[:-1], rb["segments"]):
        if s["kind"] == "process":
            ax.axhspan(y, y + s["duration"], xmin=0, xmax=0.012, color="k")
    few_zones = sum(1 for z in plan.get("zones", []) if {z["a"], z["b"]} == {a, b}) <= MAX_ZONE_LABELS
    labels = LabelPlacer(ax, dx=0.08 * xa[-1] if few_zones else 0.04 * xa[-1],
                         dy=0.03 * xb[-1] if few_zones else 0.022 * xb[-1])
    for zi in range(len(plan.get("zones", []))):
        box = _zone_box(plan, zi, a, b)
        if box is None:
            continue
        x0, x1, y0, y1 = box
        col = ZONE_COLORS[zi % len(ZONE_COLORS)]
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, edgecolor=col, lw=2))
        first = plan["zones"][zi].get("first")
        if few_zones:
            labels.text(x0, y1, f" Z{zi + 1}" + (f" ({first} first)" if first else ""), color=col,
                        fontsize=8, va="bottom", ha="left", fontweight="bold")
        else:
            labels.text(x0, y1, f"Z{zi + 1}", color=col, fontsize=5.5, va="bottom", ha="left")
    path = schedule_path(plan, [a, b])
    ax.plot(path[:, 0], path[:, 1], color="k", lw=1.8, label="schedule")
    for sp in plan.get("sync_points", []):
        if {sp["set_by"], sp["waited_by"]} != {a, b}:
            continue
        setter = _robot(plan, sp["set_by"])
        waiter_axis = path_axis(_robot(plan, sp["waited_by"]))
        p_set = path_axis(setter)[sp["after_segment"] + 1]
        p_wait = waiter_axis[sp["before_segment"]]
        x, y = (p_set, p_wait) if sp["set_by"] == a else (p_wait, p_set)
        ax.plot([x], [y], marker="D", color="#ffbf00", mec="k", ms=7 if few_zones else 5, zorder=5)
        if few_zones:
            ax.text(x, y, f" {sp['signal']}", fontsize=7, va="top", zorder=5)
    ax.set_xlim(0, xa[-1])
    ax.set_ylim(0, xb[-1])
    ax.set_xlabel(f"{a}: program progress (s, nominal durations, waits excluded)")
    ax.set_ylabel(f"{b}: program progress (s)")
    ax.set_title(f"Coordination diagram {a} × {b}")
    handles = [Patch(color="#d9efd3", label="free"), Patch(color="#e04848", label="colliding"),
               Patch(facecolor="white", edgecolor="0.7", label="not checked"),
               ax.lines[0], ax.plot([], [], "D", color="#ffbf00", mec="k", label="sync point")[0]]
    ax.legend(handles=handles, loc="lower right", fontsize=7, framealpha=0.9)
    ax.set_aspect("equal")
    return fig


def _box_faces(x0, x1, y0, y1, z0, z1):
    v = np.array([[x0, y0, z0], [x1, y0, z0], [x1, y1, z0], [x0, y1, z0],
                  [x0, y0, z1], [x1, y0, z1], [x1, y1, z1], [x0, y1, z1]])
    idx = [[0, 1, 2, 3], [4, 5, 6, 7], [0, 1, 5, 4], [2, 3, 7, 6], [1, 2, 6, 5], [0, 3, 7, 4]]
    return [v[i] for i in idx]


def plot_gcd_3d(plan: dict, names: list[str] | None = None, *,
                views: tuple[tuple[float, float], ...] = ((22, -55), (22, 35)), size: float = 5.5) -> Figure:
    """Generalized coordination diagram of three robots (thesis Fig. 2.5): a 3D box whose axes are
    the three programs. A zone between two robots does not depend on the third robot, so it is a
    prism through the whole box along the third axis; the schedule is a monotone 3D path that
    must avoid every prism. Drawn from each (elevation, azimuth) in `views`."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    names = list(names or [r["name"] for r in plan["robots"]][:3])
    if len(names) != 3:
        raise ValueError(f"plot_gcd_3d needs three robots (got {names})")
    axes_len = [path_axis(_robot(plan, n)) for n in names]
    fig = Figure(figsize=(size * len(views), size), layout="constrained")
    path = schedule_path(plan, names)
    for v, (elev, azim) in enumerate(views):
        ax = fig.add_subplot(1, len(views), v + 1, projection="3d")
        for zi, z in enumerate(plan.get("zones", [])):
            if z["a"] not in names or z["b"] not in names:
                continue
            lo, hi = [0.0] * 3, [ax_[-1] for ax_ in axes_len]
            for side in ("a", "b"):
                d = names.index(z[side])
                f, l = z[side + "_segments"]
                lo[d], hi[d] = axes_len[d][f], axes_len[d][l + 1]
            col = ZONE_COLORS[zi % len(ZONE_COLORS)]
            ax.add_collection3d(Poly3DCollection(_box_faces(lo[0], hi[0], lo[1], hi[1], lo[2], hi[2]),
                                                 facecolor=col, edgecolor=col, alpha=0.18, lw=0.5))
            c = [(lo[i] + hi[i]) / 2 for i in range(3)]
            ax.text(*c, f"Z{zi + 1}", color=col, fontsize=7)
        ax.plot(path[:, 0], path[:, 1], path[:, 2], color="k", lw=2, label="schedule")
        ax.scatter(*path[0], color="g", s=20)
        ax.scatter(*path[-1], color="k", s=20)
        ax.set_xlim(0, axes_len[0][-1])
        ax.set_ylim(0, axes_len[1][-1])
        ax.set_zlim(0, axes_len[2][-1])
        ax.set_xlabel(f"{names[0]} (s)")
        ax.set_ylabel(f"{names[1]} (s)")
        ax.set_zlabel(f"{names[2]} (s)")
        ax.view_init(elev=elev, azim=azim)
        ax.set_title(f"view {v + 1}", fontsize=9)
    fig.suptitle(f"Generalized coordination diagram {' × '.join(names)}: zones are prisms, "
                 "the schedule path avoids them")
    return fig


# ------------------------------------------------------------------------------------- station

def _shape_points(shape) -> np.ndarray:
    """Sample points (n, 3) of a shape's hull in the world frame, for 2D projections."""
    T = np.asarray(shape.T, dtype=float)
    if shape.kind == "box" and shape.size is not None:
        sx, sy, sz = np.asarray(shape.size) / 2
        local = np.array([[x, y, z] for x in (-sx, sx) for y in (-sy, sy) for z in (-sz, sz)])
    elif shape.kind in ("cylinder", "capsule"):
        r, h = shape.radius or 0.0, (shape.length or 0.0) / 2
        ang = np.linspace(0, 2 * np.pi, 24, endpoint=False)
        ring = np.stack([r * np.cos(ang), r * np.sin(ang)], 1)
        ends = (-h - r, h + r) if shape.kind == "capsule" else (-h, h)
        local = np.concatenate([np.c_[ring, np.full(len(ring), z)] for z in ends])
    elif shape.kind == "sphere":
        r = shape.radius or 0.0
        ang = np.linspace(0, 2 * np.pi, 24, endpoint=False)
        local = np.concatenate([np.c_[r * np.cos(ang), r * np.sin(ang), np.zeros(24)],
                                np.c_[r * np.cos(ang), np.zeros(24), r * np.sin(ang)],
                                np.c_[np.zeros(24), r * np.cos(ang), r * np.sin(ang)]])
    elif shape.vertices is not None:
        local = np.asarray(shape.vertices, dtype=float) * (getattr(shape, "scale", None) or 1.0)
    else:
        return np.zeros((0, 3))
    return local @ T[:3, :3].T + T[:3, 3]


def _hull2d(p: np.ndarray) -> np.ndarray:
    from scipy.spatial import ConvexHull, QhullError
    try:
        return p[ConvexHull(p).vertices]
    except (QhullError, ValueError):
        return p


SHAPE_STYLE = {"part": dict(fc="#b8c7dc", ec="#4a5f7d"), "fixture": dict(fc="#e3cfa8", ec="#8a6d3b"),
               "clamp": dict(fc="#c8c8c8", ec="#555555"), "obstacle": dict(fc="#dddddd", ec="#777777"),
               "floor": dict(fc="none", ec="#bbbbbb")}


def plot_station(plan: dict, station, *, views: tuple[str, ...] = ("top", "side"), size: float = 6.0) -> Figure:
    """The cell seen from above (x-y) and from the side (x-z): part, fixtures and other shapes, each
    robot at its home configuration, its tasks as dots in its colour numbered in execution order,
    and its sequence home -> task 1 -> ... -> home as a line."""
    from robocell.report.arm import capsule_function, tcp_function

    colors = robot_colors(plan)
    capsules, kind = capsule_function(station)
    tcp = tcp_function(station)
    dims = {"top": (0, 1, "x (m)", "y (m)", "from above"), "side": (0, 2, "x (m)", "z (m)", "from the side (looking along +y)"),
            "front": (1, 2, "y (m)", "z (m)", "from the front (looking along -x)")}
    fig = Figure(figsize=(size * len(views), size * 0.85), layout="constrained")
    for v, view in enumerate(views):
        i, j, xl, yl, title = dims[view]
        ax = fig.add_subplot(1, len(views), v + 1)
        shapes = sorted(station.environment, key=lambda s: (s.role != "floor", s.T[2, 3] if view == "top" else 0))
        for shape in shapes:
            pts = _shape_points(shape)
            if len(pts) < 3:
                continue
            style = SHAPE_STYLE.get(shape.role, SHAPE_STYLE["obstacle"])
            ax.add_patch(Polygon(_hull2d(pts[:, [i, j]]), closed=True, lw=0.8, alpha=0.9, **style))
        for r in plan["robots"]:
            name, col = r["name"], colors[r["name"]]
            try:
                setup = station.robot(name)
            except KeyError:
                continue
            home = np.asarray(r.get("home") or setup.q_home, dtype=float)
            a, b, rad = capsules(name, home)
            for p0, p1, rr in zip(a, b, rad):
                ax.plot([p0[i], p1[i]], [p0[j], p1[j]], color=col, lw=max(1.5, 40 * rr), alpha=0.35,
                        solid_capstyle="round")
            base = np.asarray(setup.T_world_base)[:3, 3]
            ax.plot(base[i], base[j], "s", color=col, ms=9, mec="k")
            ax.text(base[i], base[j], f"  {name}", fontsize=9, fontweight="bold", color=col, va="center")
            pts = [tcp(name, home)]
            for task in r.get("tasks", []):
                try:
                    pts.append(station.task(task["name"]).position)
                except KeyError:
                    pts.append(tcp(name, task["config"]))
            pts.append(tcp(name, home))
            pts = np.array(pts)
            ax.plot(pts[:, i], pts[:, j], "-", color=col, lw=1.0)
            ax.scatter(pts[1:-1, i], pts[1:-1, j], s=26, color=col, edgecolor="k", lw=0.5, zorder=4)
            for n, p in enumerate(pts[1:-1], start=1):
                ax.text(p[i], p[j], f" {n}", fontsize=6.5, zorder=5)
        ax.set_aspect("equal")
        ax.autoscale_view()
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.set_title(f"Station {title}")
        ax.grid(alpha=0.25)
    handles = [Patch(label=role, **st) for role, st in SHAPE_STYLE.items() if role != "floor"]
    handles += [Patch(color=c, label=f"{n} tasks and sequence") for n, c in colors.items()]
    fig.legend(handles=handles, loc="outside lower center", ncol=len(handles), fontsize=8, frameon=False)
    if kind == "schematic":
        fig.text(0.005, 0.005, "robots drawn as schematic arms (robocell.kinematics not available)",
                 fontsize=7, color="0.4")
    return fig


# ---------------------------------------------------------------------------------- robustness

POLICY_LABELS = {"fixed_order": "fixed order (the optimized order, kept)",
                 "fifo": "FIFO (first come, first served)",
                 "fifo_blocks": "FIFO, one interlock zone per block of colliding cells"}


def _finite(values) -> np.ndarray:
    """Cycle times as floats, without None/NaN/inf (runs that deadlocked may be recorded so)."""
    t = np.array([v for v in values if v is not None], dtype=float)
    return t[np.isfinite(t)]


def plot_robustness(plan: dict, *, width: float = 9.0) -> Figure:
    """Cycle-time distributions when motion times vary (plan["robustness"]): a histogram per
    interlocking policy, with the nominal cycle time; deadlocked runs counted in the legend."""
    rob = plan.get("robustness") or {}
    policies = rob.get("policies") or {}
    fig = Figure(figsize=(width, 3.8), layout="constrained")
    ax = fig.add_subplot()
    all_t = np.concatenate([_finite(p.get("cycle_times", [])) for p in policies.values()] or [[0.0]])
    if all_t.size == 0:
        all_t = np.zeros(1)
    bins = np.linspace(all_t.min(), all_t.max() + 1e-9, 30) if all_t.size > 1 else 10
    for k, (name, p) in enumerate(policies.items()):
        t = _finite(p.get("cycle_times", []))
        label = POLICY_LABELS.get(name, name)
        if t.size:
            label += f": mean {t.mean():.2f} s, max {t.max():.2f} s"
        label += f", {p.get('deadlocks', 0)} deadlocks, {p.get('collisions', 0)} collisions"
        ax.hist(t, bins=bins, alpha=0.55, label=label, color=["#1f77b4", "#d62728", "#2ca02c"][k % 3],
                edgecolor="k", lw=0.3)
    if plan.get("cycle_time"):
        ax.axvline(plan["cycle_time"], color="k", ls="--", lw=1, label=f"nominal cycle time {plan['cycle_time']:.2f} s")
    ax.set_xlabel("cycle time (s)")
    ax.set_ylabel("runs")
    pert = rob.get("perturbation")
    ax.set_title(f"Robustness: {rob.get('runs', '?')} runs, motion times varied by "
                 f"±{100 * pert:.0f} %" if pert is not None else "Robustness")
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.2), frameon=False)
    return fig
