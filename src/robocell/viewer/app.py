"""`robocell view DIR`: the plan replayed in 3D in the browser, served by viser on 127.0.0.1.

    viewer = serve(plan, station, port=8080, block=False)   # returns at once
    print(viewer.url); viewer.show(3.2); viewer.stop()

The scene: floor grid, part (blue), fixtures and clamps, each robot as its collision capsules in its
colour, the tasks as dots, and each zone's shared volume (where the two robots' swept volumes
meet) as translucent voxels; the volume of a zone lights up while a robot is inside it. A red
sphere marks a robot that waits, and the side panel says for which signal. GUI: time slider,
play/pause, speed, toggles for the volumes and labels.
"""
from __future__ import annotations

import threading
import time

import numpy as np

from robocell.errors import BackendNotAvailable
from robocell.report.plots import ROBOT_COLORS, SHAPE_STYLE, ZONE_COLORS
from robocell.viewer.replay import Replay, shared_volumes

HOST = "127.0.0.1"
MAX_ZONE_LABELS = 12     # more zones: only the zones held at the current time are labelled
VOLUME_BUDGET = 20.0     # s spent on shared volumes at start-up; later zones are left out (noted)


def _require_viser():
    try:
        import viser  # noqa: F401
    except ImportError:
        raise BackendNotAvailable(
            "the 3D viewer needs the optional package viser; install it with "
            "`pip install 'robocell[viewer]'` (or `pip install viser`)") from None
    return viser


def _rgb(hex_colour: str) -> tuple[int, int, int]:
    h = hex_colour.lstrip("#")
    return tuple(int(h[i:i + 2], 16) for i in (0, 2, 4))


def _wxyz_from_R(R: np.ndarray) -> np.ndarray:
    from scipy.spatial.transform import Rotation
    x, y, z, w = Rotation.from_matrix(R).as_quat()
    return np.array([w, x, y, z])


def _wxyz_z_to(d: np.ndarray) -> np.ndarray:
    """Quaternion (w, x, y, z) turning the z axis onto direction d."""
    d = d / max(np.linalg.norm(d), 1e-12)
    z = np.array([0.0, 0.0, 1.0])
    c = float(np.dot(z, d))
    if c < -0.999999:
        return np.array([0.0, 1.0, 0.0, 0.0])
    axis = np.cross(z, d)
    q = np.array([1.0 + c, *axis])
    return q / np.linalg.norm(q)


def _capsule_mesh(radius: float, length: float):
    import trimesh
    m = trimesh.creation.capsule(height=max(length, 1e-4), radius=radius, count=[10, 10])
    return np.asarray(m.vertices, dtype=np.float32), np.asarray(m.faces, dtype=np.int32)


class Viewer:
    """A running viewer. `show(t)` puts the scene at time t; `stop()` shuts the server down."""

    def __init__(self, plan: dict, station=None, *, host: str = HOST, port: int = 8080,
                 voxel: float | None = None):
        viser = _require_viser()
        if isinstance(port, bool) or not isinstance(port, int) or not 1 <= port <= 65535:
            from robocell.errors import StationError
            raise StationError("port must be an integer from 1 to 65535", key="port", value=port,
                               fix="e.g. --port 8080")
        self.replay = Replay(plan, station)
        self.plan = plan
        self.server = viser.ViserServer(host=host, port=port, label="robocell view", verbose=False)
        # no share button: it opens a tunnel through an outside server, and the viewer stays local
        self.server.gui.configure_theme(show_share_button=False)
        self.host, self.port = host, self.server.get_port()
        self.url = f"http://{self.host}:{self.port}"
        self.playing = False
        self.speed = 1.0
        self.t = 0.0
        self._lock = threading.RLock()
        self._setting_slider = False
        self._stopped = False
        scene = self.server.scene
        try:
            scene.configure_environment_map(hdri=None)      # no HDRI: nothing fetched from a CDN
        except Exception:
            pass
        scene.set_up_direction("+z")
        scene.add_light_hemisphere("/light", sky_color=(255, 255, 255), ground_color=(120, 120, 120),
                                   intensity=1.2)
        self._place_camera(station)
        scene.add_grid("/floor", width=8.0, height=8.0, cell_size=0.5, position=(0, 0, 0.001))
        self._add_environment(station)
        self.colors = {n: ROBOT_COLORS[i % len(ROBOT_COLORS)] for i, n in enumerate(self.replay.names)}
        self._add_robots(station)
        if voxel is None:       # coarser voxels when there are many zones: faster start-up
            voxel = 0.08 if len(plan.get("zones", [])) <= 30 else 0.12
        from robocell.progress import stage
        with stage("viewer: shared volumes of the zones"):
            self.volumes = shared_volumes(self.replay, voxel=voxel, time_budget=VOLUME_BUDGET)
        self.num_missing_volumes = len(plan.get("zones", [])) - len(self.volumes)
        self._add_volumes()
        self._add_gui()
        self.show(0.0)

    # ------------------------------------------------------------------ scene
    def _place_camera(self, station):
        """Look at the middle of the cell from the front-left, far enough to see all of it."""
        pts = [np.asarray(s.T_world_base)[:3, 3] for s in station.robots] if station is not None else []
        if station is not None:
            pts += [np.asarray(sh.T)[:3, 3] for sh in station.environment if sh.role != "floor"]
        pts = np.array(pts) if pts else np.zeros((1, 3))
        center = pts.mean(axis=0) + [0.0, 0.0, 0.4]
        extent = max(2.0, float(np.ptp(pts[:, :2], axis=0).max()))
        cam = self.server.initial_camera
        cam.look_at = tuple(center)
        cam.position = tuple(center + np.array([0.75, -1.0, 0.65]) * extent * 0.85)

    def _add_environment(self, station):
        scene = self.server.scene
        if station is None:
            return
        for shape in station.environment:
            if shape.role == "floor":
                continue
            col = _rgb(SHAPE_STYLE.get(shape.role, SHAPE_STYLE["obstacle"])["fc"])
            T = np.asarray(shape.T, dtype=float)
            kw = dict(position=T[:3, 3], wxyz=_wxyz_from_R(T[:3, :3]))
            name = f"/cell/{shape.role}/{shape.name}"
            if shape.kind == "box" and shape.size is not None:
                scene.add_box(name, color=col, dimensions=tuple(shape.size), **kw)
            elif shape.kind in ("cylinder", "capsule"):
                scene.add_cylinder(name, radius=shape.radius or 0.05, height=shape.length or 0.1, color=col, **kw)
            elif shape.kind == "sphere":
                scene.add_icosphere(name, radius=shape.radius or 0.05, color=col, **kw)
            elif shape.vertices is not None and shape.faces is not None:
                scene.add_mesh_simple(name, np.asarray(shape.vertices, np.float32),
                                      np.asarray(shape.faces, np.int32), color=col, **kw)
        pts, cols = [], []
        for i, r in enumerate(self.plan["robots"]):
            for task in r.get("tasks", []):
                try:
                    pts.append(station.task(task["name"]).position)
                    cols.append(_rgb(ROBOT_COLORS[i % len(ROBOT_COLORS)]))
                except KeyError:
                    continue
        if pts:
            scene.add_point_cloud("/cell/tasks", points=np.asarray(pts, np.float32),
                                  colors=np.asarray(cols, np.uint8), point_size=0.04, point_shape="circle")

    def _add_robots(self, station):
        scene = self.server.scene
        self._caps = {}
        self._wait_marks = {}
        self._labels = {}
        for name in self.replay.names:
            a, b, r = self.replay.capsules(name, 0.0)
            col = _rgb(self.colors[name])
            handles = []
            for k, (p0, p1, rad) in enumerate(zip(a, b, r)):
                v, f = _capsule_mesh(float(rad), float(np.linalg.norm(p1 - p0)))
                handles.append(scene.add_mesh_simple(f"/robots/{name}/capsule{k}", v, f, color=col,
                                                     opacity=None))
            self._caps[name] = handles
            self._wait_marks[name] = scene.add_icosphere(f"/robots/{name}/waiting", radius=0.22,
                                                         color=(230, 30, 30), opacity=0.45, visible=False)
            base = (np.asarray(station.robot(name).T_world_base)[:3, 3] if station is not None else a[0])
            self._labels[name] = scene.add_label(f"/labels/{name}", name, position=base + [0, 0, 0.05])

    def _add_volumes(self):
        import trimesh
        scene = self.server.scene
        self._vol_handles = {}
        self._zone_labels = {}
        for vol in self.volumes:
            if len(vol.centers) == 0:
                continue
            box = trimesh.creation.box(extents=[vol.voxel] * 3)
            col = _rgb(ZONE_COLORS[vol.zone % len(ZONE_COLORS)])
            n = len(vol.centers)
            self._vol_handles[vol.zone] = scene.add_batched_meshes_simple(
                f"/shared_volumes/Z{vol.zone + 1}", np.asarray(box.vertices, np.float32),
                np.asarray(box.faces, np.int32), batched_wxyzs=np.tile([1.0, 0, 0, 0], (n, 1)),
                batched_positions=vol.centers.astype(np.float32), batched_colors=col, opacity=0.18,
                cast_shadow=False, receive_shadow=False)
            self._vol_handles[(vol.zone, "active")] = scene.add_batched_meshes_simple(
                f"/shared_volumes/Z{vol.zone + 1}_held", np.asarray(box.vertices, np.float32),
                np.asarray(box.faces, np.int32), batched_wxyzs=np.tile([1.0, 0, 0, 0], (n, 1)),
                batched_positions=vol.centers.astype(np.float32), batched_colors=col, opacity=0.5,
                cast_shadow=False, receive_shadow=False, visible=False)
            c = vol.centers.mean(axis=0)
            self._zone_labels[vol.zone] = scene.add_label(f"/labels/Z{vol.zone + 1}", f"Z{vol.zone + 1}",
                                                          position=c)

    def _add_gui(self):
        gui = self.server.gui
        dur = max(self.replay.duration, 1e-3)
        from robocell.export.plan import station_label
        gui.add_markdown(f"**robocell** · {station_label(self.plan)} · cycle time {dur:.2f} s")
        if self.num_missing_volumes:
            gui.add_markdown(f"_shared volumes of {self.num_missing_volumes} zones not computed "
                             f"(time budget {VOLUME_BUDGET:.0f} s)_")
        self.gui_time = gui.add_slider("Time (s)", min=0.0, max=round(dur, 2), step=0.02, initial_value=0.0)
        self.gui_play = gui.add_button("Play / pause")
        self.gui_speed = gui.add_dropdown("Speed", options=("0.25", "0.5", "1", "2", "4"), initial_value="1")
        self.gui_volumes = gui.add_checkbox("Shared volumes", initial_value=True)
        self.gui_labels = gui.add_checkbox("Labels", initial_value=True)
        self.gui_state = gui.add_markdown("")

        @self.gui_time.on_update
        def _(_event):
            if not self._setting_slider and abs(self.gui_time.value - self.t) > 0.011:
                self.show(float(self.gui_time.value))

        @self.gui_play.on_click
        def _(_event):
            self.playing = not self.playing

        @self.gui_speed.on_update
        def _(_event):
            self.speed = float(self.gui_speed.value)

        @self.gui_volumes.on_update
        def _(_event):
            self.show(self.t)

        @self.gui_labels.on_update
        def _(_event):
            for h in self._labels.values():
                h.visible = bool(self.gui_labels.value)
            self.show(self.t)

    # ------------------------------------------------------------------ state
    def show(self, t: float) -> dict[str, str]:
        """Put every robot at time t; returns the per-robot state lines shown in the panel."""
        with self._lock:
            self.t = float(np.clip(t, 0.0, self.replay.duration))
            with self.server.atomic():
                for name in self.replay.names:
                    a, b, _ = self.replay.capsules(name, self.t)
                    for h, p0, p1 in zip(self._caps[name], a, b):
                        h.position = (p0 + p1) / 2
                        h.wxyz = _wxyz_z_to(p1 - p0)
                    waiting = self.replay.wait(name, self.t) is not None
                    mark = self._wait_marks[name]
                    mark.visible = waiting
                    if waiting:
                        mark.position = b[-1]
                held = self.replay.zones_held(self.t)
                show_vol = bool(self.gui_volumes.value) if hasattr(self, "gui_volumes") else True
                labels_on = bool(self.gui_labels.value) if hasattr(self, "gui_labels") else True
                few = len(self._zone_labels) <= MAX_ZONE_LABELS
                for zi, h in self._zone_labels.items():   # many zones: label only the held ones
                    h.visible = labels_on and show_vol and (few or zi in held)
                for key, h in self._vol_handles.items():
                    if isinstance(key, tuple):
                        h.visible = show_vol and key[0] in held
                    else:
                        h.visible = show_vol and key not in held
                state = self.replay.state(self.t)
                lines = [f"**t = {self.t:.2f} s**"]
                for name, text in state.items():
                    lines.append(f"- **{name}**: {text}" if not text.startswith("WAITS")
                                 else f"- **{name}**: <span style='color:#d62728'>{text}</span>")
                if held:
                    lines.append("- zones held: " + ", ".join(f"Z{z + 1} by {r}" for z, r in sorted(held.items())))
                if hasattr(self, "gui_state"):
                    self.gui_state.content = "\n".join(lines)
                if hasattr(self, "gui_time") and abs(self.gui_time.value - self.t) > 0.011:
                    self._setting_slider = True
                    try:
                        self.gui_time.value = round(self.t, 2)
                    finally:
                        self._setting_slider = False
        self.state = state
        return state

    def step(self, dt: float) -> None:
        """Advance the replay by dt of wall time when playing (wraps at the end of the cycle)."""
        if not self.playing:
            return
        t = self.t + dt * self.speed
        if t > self.replay.duration:
            t = 0.0
        self.show(t)

    def run(self, fps: float = 20.0) -> None:
        """Replay loop until stop() or Ctrl-C."""
        last = time.monotonic()
        while not self._stopped:
            time.sleep(1.0 / fps)
            now = time.monotonic()
            self.step(now - last)
            last = now

    def stop(self) -> None:
        self._stopped = True
        self.server.stop()


def serve(plan: dict, station=None, *, host: str = HOST, port: int = 8080, block: bool = True,
          voxel: float | None = None) -> Viewer:
    """Start the viewer. block=True runs the replay loop until Ctrl-C (then stops the server and
    returns); block=False returns the running Viewer (call viewer.stop())."""
    viewer = Viewer(plan, station, host=host, port=port, voxel=voxel)
    if not block:
        threading.Thread(target=viewer.run, daemon=True).start()
        return viewer
    try:
        viewer.run()
    except KeyboardInterrupt:
        pass
    finally:
        viewer.stop()
    return viewer
