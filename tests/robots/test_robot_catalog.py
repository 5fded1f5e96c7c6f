"""The robot catalog: coverage, sources, and agreement with the public tables it was built from."""
import csv
import re

import numpy as np
import pytest

from robocell.errors import StationError
from robocell.robots import catalog
from robocell.robots.build_catalog import ACCEL_TIME, SELECTION, params_from_row
from robocell.robots.urdf_table import arm_joints, default_data_dir, load_urdf_joints

DATA = default_data_dir()
needs_data = pytest.mark.skipif(
    DATA is None, reason="../shared/data/robot_kinematics_opw not found (set ROBOCELL_DATA)")


def test_catalog_covers_the_requested_robots():
    specs = catalog.load_catalog()
    assert len(specs) >= 10
    for name in ["abb_irb2400", "abb_irb4600_60_205", "abb_irb6640_185_280", "abb_irb6700_200_260",
                 "kuka_kr6_r700_sixx", "kuka_kr16_2", "kuka_kr210_r3100_2", "fanuc_m20ia",
                 "staubli_tx2_90"]:
        assert name in specs
    assert {s.vendor for s in specs.values()} == {"abb", "kuka", "fanuc", "staubli"}


def test_every_row_names_its_sources_and_is_sane():
    commit = re.compile(r"[\w-]+/[\w-]+@[0-9a-f]{40} \S+")
    for s in catalog.load_catalog().values():
        assert re.fullmatch(r"[a-z0-9_]+", s.name), s.name
        opw, limits = s.source.split("; limits: ")
        assert commit.search(opw) and commit.search(limits), s.source
        assert np.all(s.q_min < s.q_max)
        assert np.all(s.qd_max > 0)
        np.testing.assert_allclose(s.qdd_max, s.qd_max / ACCEL_TIME, rtol=1e-4)
        assert np.all(s.q_home >= s.q_min) and np.all(s.q_home <= s.q_max)
        assert s.opw.reach > 0.5
        assert "OPW FK = URDF chain" in s.fk_check


def test_unknown_robot_is_a_clear_error():
    with pytest.raises(StationError) as e:
        catalog.get_spec("abb_irb2401")
    msg = str(e.value)
    assert "abb_irb2401" in msg and "abb_irb2400" in msg and "choose one of" in msg


@needs_data
def test_catalog_values_equal_the_public_tables():
    """Every number in catalog.csv equals the shared tables (OPW row and URDF joints)."""
    urdf = load_urdf_joints(DATA / "urdf_joints.csv")
    opw = {}
    with open(DATA / "opw_parameters.csv", newline="") as f:
        for r in csv.DictReader(f):
            opw.setdefault(r["model"], []).append(r)
    with open(DATA / "opw_derived_from_urdf_abb.csv", newline="") as f:
        derived = {r["model"]: r for r in csv.DictReader(f)}
    specs = catalog.load_catalog()
    for name, _vendor, (table, key), urdf_model, _label in SELECTION:
        if name not in specs:
            continue
        s = specs[name]
        rows = opw[key] if table == "opw" else [derived[key]]
        ref = [params_from_row(r) for r in rows]
        assert any(all(abs(getattr(p, k) - getattr(s.opw, k)) < 1e-12
                       for k in ("a1", "a2", "b", "c1", "c2", "c3", "c4"))
                   and np.allclose(p.offsets, s.opw.offsets) and p.signs == s.opw.signs
                   for p in ref), name
        joints = arm_joints(urdf[urdf_model])
        np.testing.assert_allclose(s.q_min, [j.lower for j in joints], atol=2e-5)
        np.testing.assert_allclose(s.q_max, [j.upper for j in joints], atol=2e-5)
        np.testing.assert_allclose(s.qd_max, [j.velocity for j in joints], rtol=1e-5)
