"""Structural checks of the plots: the artists that carry the information are there and right."""
import numpy as np
import pytest
from matplotlib.collections import QuadMesh
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from robocell.report import plot_gantt, plot_gcd_3d, plot_pair_diagram, plot_robustness, plot_station
from robocell.report.plots import pair_cells, path_axis, path_progress, schedule_path


def test_fixture_plan_is_consistent(plan):
    for r in plan["robots"]:
        segs = r["segments"]
        for s0, s1 in zip(segs, segs[1:]):
            assert s1["start"] >= s0["start"] + s0["duration"] - 1e-9
        traj = np.array(r["trajectory"])
        assert traj.shape[1] == 7 and np.all(np.diff(traj[:, 0]) > 0)
    assert plan["lower_bound"] <= plan["schedule_makespan"] <= plan["cycle_time"]
    assert plan["zones"] and plan["sync_points"]


def test_schedule_never_enters_a_zone(plan):
    """The path in each pair's diagram stays out of every zone interior (the fixture's zones hold)."""
    names = [r["name"] for r in plan["robots"]]
    for z in plan["zones"]:
        path = schedule_path(plan, names)
        ia, ib = names.index(z["a"]), names.index(z["b"])
        xa, xb = path_axis(plan["robots"][ia]), path_axis(plan["robots"][ib])
        x0, x1 = xa[z["a_segments"][0]], xa[z["a_segments"][1] + 1]
        y0, y1 = xb[z["b_segments"][0]], xb[z["b_segments"][1] + 1]
        u = np.linspace(0, 1, 50)[:, None]
        dense = np.concatenate([p0 + u * (p1 - p0) for p0, p1 in zip(path[:-1], path[1:])])
        inside = (dense[:, ia] > x0 + 1e-6) & (dense[:, ia] < x1 - 1e-6) & \
                 (dense[:, ib] > y0 + 1e-6) & (dense[:, ib] < y1 - 1e-6)
        assert not inside.any(), z


def test_path_progress_stops_during_waits(plan):
    r = next(r for r in plan["robots"] if r["waits"])
    w = r["waits"][0]
    t = np.array([w["start"] + 1e-3, w["start"] + w["duration"] - 1e-3])
    p = path_progress(r, t)
    assert p[0] == pytest.approx(p[1])


def test_gantt_has_a_bar_per_segment_and_wait(plan):
    fig = plot_gantt(plan)
    assert isinstance(fig, Figure)
    ax = fig.axes[0]
    bars = [p for p in ax.patches if isinstance(p, Rectangle)]
    num_segments = sum(len(r["segments"]) for r in plan["robots"])
    num_waits = sum(len(r["waits"]) for r in plan["robots"])
    assert len(bars) >= num_segments + num_waits
    assert [t.get_text() for t in ax.get_yticklabels()] == [r["name"] for r in plan["robots"]]
    texts = {t.get_text() for t in ax.texts}
    assert {sp["signal"] for sp in plan["sync_points"]} <= texts
    assert {f"Z{i + 1}" for i in range(len(plan["zones"]))} <= texts
    assert ax.get_xlabel().startswith("time")


def test_pair_diagram_cells_zones_path(plan):
    fig = plot_pair_diagram(plan, "R1", "R2")
    ax = fig.axes[0]
    mesh = [c for c in ax.collections if isinstance(c, QuadMesh)]
    assert len(mesh) == 1
    grid = pair_cells(plan, "R1", "R2")
    assert (np.asarray(mesh[0].get_array()).reshape(grid.T.shape) == grid.T).all()
    assert (grid == 2).any() and (grid == 1).any()
    zone_boxes = [p for p in ax.patches if isinstance(p, Rectangle) and not p.get_fill()]
    assert len(zone_boxes) == sum(1 for z in plan["zones"] if {z["a"], z["b"]} == {"R1", "R2"})
    path = ax.lines[0].get_xydata()
    assert np.all(np.diff(path[:, 0]) >= -1e-9) and np.all(np.diff(path[:, 1]) >= -1e-9)  # monotone
    assert path[-1] == pytest.approx([path_axis(plan["robots"][0])[-1], path_axis(plan["robots"][1])[-1]])
    # swapping the robots transposes the cells
    assert (pair_cells(plan, "R2", "R1") == grid.T).all()


def test_gcd_3d_has_a_prism_per_zone(plan):
    fig = plot_gcd_3d(plan, ["R1", "R2", "R3"], views=((20, -60),))
    ax = fig.axes[0]
    assert ax.name == "3d"
    assert len(ax.collections) >= len(plan["zones"])
    with pytest.raises(ValueError):
        plot_gcd_3d(plan, ["R1", "R2"])


def test_station_views(plan, station):
    fig = plot_station(plan, station)
    assert [ax.get_ylabel() for ax in fig.axes] == ["y (m)", "z (m)"]
    top = fig.axes[0]
    dots = [c for c in top.collections if c.get_offsets().shape[0] > 1]
    assert sum(len(c.get_offsets()) for c in dots) == len(station.tasks)
    # the first task dot of R1 sits at the task's x, y
    first = station.task(plan["robots"][0]["tasks"][0]["name"]).position
    assert np.allclose(dots[0].get_offsets()[0], first[:2])


def test_robustness_histograms(plan):
    fig = plot_robustness(plan)
    ax = fig.axes[0]
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any(l.startswith("fixed order") for l in labels) and any(l.startswith("FIFO") for l in labels)
    counted = sum(p.get_height() for p in ax.patches)
    runs = sum(len(p["cycle_times"]) for p in plan["robustness"]["policies"].values())
    assert counted == runs


def test_station_view_of_the_default_station_uses_real_kinematics():
    """The built-in default station drawn with the real robot models (not the schematic arm)."""
    station_mod = pytest.importorskip("robocell.station")
    load_station = getattr(station_mod, "load_station", None)
    if load_station is None:
        pytest.skip("robocell.station.load_station not available")
    from robocell.report.arm import capsule_function
    station = load_station("stud-welding-4r")
    _, kind = capsule_function(station)
    assert kind == "kinematics"
    robots = [{"name": r.name, "model": r.model, "home": list(map(float, r.q_home)),
               "tasks": [{"name": t.name} for t in station.tasks if station.allowed(t)[0] == r.name][:6]}
              for r in station.robots]
    fig = plot_station({"robots": robots}, station)
    top = fig.axes[0]
    dots = [c for c in top.collections if len(c.get_offsets()) > 0]
    assert sum(len(c.get_offsets()) for c in dots) == sum(len(r["tasks"]) for r in robots)
    assert not any("schematic" in t.get_text() for t in fig.texts)


def test_label_placer_keeps_labels_apart():
    from matplotlib.figure import Figure
    from robocell.report.plots import LabelPlacer
    ax = Figure().add_subplot()
    lp = LabelPlacer(ax, dx=1.0, dy=1.0, tries=2)
    assert lp.text(0, 10, "a") and lp.text(0.2, 10, "b") and lp.text(0.3, 10, "c")
    assert not lp.text(0.1, 10, "d")                 # three steps down are taken
    assert lp.text(5, 10, "e")
    ys = sorted(y for x, y in lp.placed if x < 1)
    assert all(b - a >= 1.0 - 1e-9 for a, b in zip(ys, ys[1:]))
    assert len(ax.texts) == 4
