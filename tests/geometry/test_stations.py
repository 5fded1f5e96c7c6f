"""The collision world on the built-in stations with the real robot models (robocell.kinematics)."""
import numpy as np
import pytest

from robocell.geometry import CollisionWorld
from robocell.kinematics import build_robot_model
from robocell.station import load_station


@pytest.fixture(scope="module")
def cell():
    st = load_station("stud-welding-4r")
    models = {r.name: build_robot_model(r) for r in st.robots}
    return st, models, CollisionWorld(st, models)


def test_compiled_env_equals_coal_on_station(cell):
    st, models, world = cell
    wc = CollisionWorld(st, models, use_coal=True)
    rng = np.random.default_rng(0)
    for r in st.robots:
        m = models[r.name]
        for q in rng.uniform(m.q_min, m.q_max, (40, 6)):
            a = world.env_distance(r.name, q)
            b = wc.env_distance(r.name, q)
            if b > 1e-7:
                assert a == pytest.approx(b, abs=1e-6)
            else:
                assert a <= 1e-6


def test_capsules_match_model(cell):
    st, models, world = cell
    r = st.robots[1].name
    q = models[r].q_home + 0.3
    a, b, rad, _ = world.capsules(r, q)
    ma, mb, mr = models[r].capsules_world(q)
    np.testing.assert_allclose(a, ma, atol=1e-12)
    np.testing.assert_allclose(b, mb, atol=1e-12)
    np.testing.assert_allclose(rad, mr)


def test_batched_self_distances_real_model(cell):
    st, models, world = cell
    r = st.robots[0].name
    m = models[r]
    Q = np.random.default_rng(1).uniform(m.q_min, m.q_max, (30, 6))
    np.testing.assert_allclose(world.self_distances(r, Q), [world.self_distance(r, q) for q in Q])


def test_home_is_free_and_certified_home_to_home(cell):
    st, models, world = cell
    for r in st.robots:
        assert world.is_free(r.name, r.q_home)
    a, b = st.robots[0], st.robots[1]
    res = world.check_segment_pair(a.name, a.q_home, a.q_home, b.name, b.q_home, b.q_home)
    assert res.free == (world.pair_distance(a.name, a.q_home, b.name, b.q_home)
                        >= st.requirements.clearance_robot_robot)
