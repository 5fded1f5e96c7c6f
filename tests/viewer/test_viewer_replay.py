"""What the viewer shows, checked without a browser: positions, waits, zone holdings, volumes."""
import sys

import numpy as np
import pytest

from robocell.errors import BackendNotAvailable
from robocell.report.arm import segment_distance
from robocell.viewer import Replay, shared_volumes


@pytest.fixture(scope="module")
def replay(plan, station):
    return Replay(plan, station)


def test_q_follows_the_trajectory(replay, plan):
    r = plan["robots"][0]
    traj = np.array(r["trajectory"])
    for row in traj[::7]:
        assert np.allclose(replay.q(r["name"], row[0]), row[1:])
    seg = r["segments"][3]
    assert np.allclose(replay.q(r["name"], seg["start"] + seg["duration"] / 2),
                       (np.array(seg["q_start"]) + np.array(seg["q_end"])) / 2, atol=1e-3)


def test_waits_and_zone_holdings(replay, plan):
    robot = next(r for r in plan["robots"] if r["waits"])
    w = robot["waits"][0]
    t = w["start"] + w["duration"] / 2
    assert replay.wait(robot["name"], t) == w
    assert replay.state(t)[robot["name"]].startswith("WAITS")
    assert np.allclose(replay.q(robot["name"], w["start"] + 1e-3), replay.q(robot["name"], t))
    # at any time, a zone is held by at most one robot (the schedule respects the zones)
    for t in np.linspace(0, replay.duration, 400):
        for zi, z in enumerate(plan["zones"]):
            inside = []
            for side in ("a", "b"):
                segs = replay.robots[z[side]]["segments"]
                f, l = z[side + "_segments"]
                inside.append(segs[f]["start"] <= t < segs[l]["start"] + segs[l]["duration"])
            assert not all(inside), (t, zi)


def test_shared_volumes_lie_in_both_swept_volumes(replay, plan):
    vols = shared_volumes(replay, voxel=0.1)
    assert len(vols) == len(plan["zones"])
    assert sum(len(v.centers) for v in vols) > 0
    from robocell.viewer.replay import _swept
    for v in vols:
        if len(v.centers) == 0:
            continue
        z = plan["zones"][v.zone]
        for side in ("a", "b"):
            a, b, r = _swept(replay, z[side], *z[side + "_segments"])
            d = segment_distance(v.centers, v.centers, a, b) - r[None, :]
            assert d.min(axis=1).max() <= v.voxel / 2 + 1e-9


def test_clear_message_without_viser(monkeypatch):
    from robocell.viewer import app
    monkeypatch.setitem(sys.modules, "viser", None)      # import viser now raises ImportError
    with pytest.raises(BackendNotAvailable, match="pip install"):
        app._require_viser()


def test_shared_volumes_time_budget_stops_early(replay):
    assert len(shared_volumes(replay, voxel=0.2, time_budget=0.0)) == 1
