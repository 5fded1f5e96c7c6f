"""Regenerate `catalog.csv` from the public tables in `../shared/data/robot_kinematics_opw/`.

    python -m robocell.robots.build_catalog [DATA_DIR]

Every robot is checked before it is written: the forward kinematics of its OPW parameters must
equal the manufacturer-zero URDF joint chain (urdf_joints.csv) at random configurations, up to one
constant flange transform (`check_against_urdf`). Rows that disagree are reported and dropped.
Joint limits and maximum speeds come from the URDF; maximum accelerations are not published and
follow the rule `qdd_max = qd_max / ACCEL_TIME` (full speed reached in ACCEL_TIME seconds).
"""
from __future__ import annotations

import csv
import sys
from pathlib import Path

import numpy as np

from robocell.kinematics.opw import OPWParameters, opw_fk
from robocell.robots.urdf_table import arm_joints, chain_fk, default_data_dir, load_urdf_joints

ACCEL_TIME = 0.5   # s; documented, conservative rule for the unpublished maximum accelerations

# catalog name, vendor, (opw table, model in that table), urdf model, label
SELECTION = [
    ("abb_irb120_3_58", "abb", ("derived", "irb120_3_58"), "irb120_3_58", "ABB IRB 120-3/0.58"),
    ("abb_irb1200_7_70", "abb", ("derived", "irb1200_7_70"), "irb1200_7_70", "ABB IRB 1200-7/0.7"),
    ("abb_irb1600_8_145", "abb", ("opw", "irb1600_8_145"), "irb1600_8_145", "ABB IRB 1600-8/1.45"),
    ("abb_irb2400", "abb", ("opw", "irb2400_10"), "irb2400", "ABB IRB 2400-10/1.55"),
    ("abb_irb2600_12_165", "abb", ("opw", "irb2600_12_165"), "irb2600_12_165",
     "ABB IRB 2600-12/1.65"),
    ("abb_irb4600_60_205", "abb", ("opw", "irb4600_60_205"), "irb4600_60_205",
     "ABB IRB 4600-60/2.05"),
    ("abb_irb4600_40_255", "abb", ("derived", "irb4600_40_255"), "irb4600_40_255",
     "ABB IRB 4600-40/2.55"),
    ("abb_irb4600_20_250", "abb", ("derived", "irb4600_20_250"), "irb4600_20_250",
     "ABB IRB 4600-20/2.50"),
    ("abb_irb6600_225_255", "abb", ("derived", "irb6600_225_255"), "irb6600_225_255",
     "ABB IRB 6600-225/2.55"),
    ("abb_irb6640_185_280", "abb", ("derived", "irb6640_185_280"), "irb6640_185_280",
     "ABB IRB 6640-185/2.80"),
    ("abb_irb6700_200_260", "abb", ("derived", "irb6700_200_260"), "irb6700_200_260",
     "ABB IRB 6700-200/2.60"),
    ("abb_irb6700_235_265", "abb", ("derived", "irb6700_235_265"), "irb6700_235_265",
     "ABB IRB 6700-235/2.65"),
    ("abb_irb6650s_125_350", "abb", ("derived", "irb6650s_125_350"), "irb6650s_125_350",
     "ABB IRB 6650S-125/3.50"),
    ("abb_irb7600_150_350", "abb", ("derived", "irb7600_150_350"), "irb7600_150_350",
     "ABB IRB 7600-150/3.50"),
    ("kuka_kr6_r700_sixx", "kuka", ("opw", "kr6r700sixx"), "kr6r700sixx", "KUKA KR 6 R700 sixx"),
    ("kuka_kr6_r900_2", "kuka", ("opw", "kr6r900_2"), "kr6r900_2", "KUKA KR 6 R900-2"),
    ("kuka_kr10_r1100_2", "kuka", ("opw", "kr10r1100_2"), "kr10r1100_2", "KUKA KR 10 R1100-2"),
    ("kuka_kr10_r1420", "kuka", ("opw", "kr10r1420"), "kr10r1420", "KUKA KR 10 R1420"),
    ("kuka_kr16_2", "kuka", ("opw", "kr16_2"), "kr16_2", "KUKA KR 16-2"),
    ("kuka_kr16_r1610_2", "kuka", ("opw", "kr16_r1610_2"), "kr16_r1610_2", "KUKA KR 16 R1610-2"),
    ("kuka_kr16_r2010_2", "kuka", ("opw", "kr16_r2010_2"), "kr16_r2010_2", "KUKA KR 16 R2010-2"),
    ("kuka_kr20_r1810_2", "kuka", ("opw", "kr20_r1810_2"), "kr20_r1810_2", "KUKA KR 20 R1810-2"),
    ("kuka_kr50_r2100", "kuka", ("opw", "kr50_r2100"), "kr50_r2100", "KUKA KR 50 R2100"),
    ("kuka_kr60ha", "kuka", ("opw", "kr60ha"), "kr60ha", "KUKA KR 60 HA"),
    ("kuka_kr150_r3100_2", "kuka", ("opw", "kr150r3100_2"), "kr150r3100_2",
     "KUKA KR 150 R3100-2"),
    ("kuka_kr210_r3100_2", "kuka", ("opw", "kr210_r3100-2"), "kr210_r3100-2",
     "KUKA KR 210 R3100-2"),
    ("kuka_kr270_r2700", "kuka", ("opw", "kr270r2700"), "kr270r2700", "KUKA KR 270 R2700"),
    ("kuka_kr420_r3330", "kuka", ("opw", "kr420r3330"), "kr420r3330", "KUKA KR 420 R3330"),
    ("fanuc_lrmate200ib", "fanuc", ("opw", "lrmate200ib"), "lrmate200ib", "FANUC LR Mate 200iB"),
    ("fanuc_lrmate200ic", "fanuc", ("opw", "lrmate200ic"), "lrmate200ic", "FANUC LR Mate 200iC"),
    ("fanuc_m10ia", "fanuc", ("opw", "m10ia"), "m10ia", "FANUC M-10iA"),
    ("fanuc_m10ia7l", "fanuc", ("opw", "m10ia7l"), "m10ia7l", "FANUC M-10iA/7L"),
    ("fanuc_m6ib", "fanuc", ("opw", "m6ib"), "m6ib", "FANUC M-6iB"),
    ("fanuc_m16ib20", "fanuc", ("opw", "m16ib20"), "m16ib20", "FANUC M-16iB/20"),
    ("fanuc_m20ia", "fanuc", ("opw", "m20ia"), "m20ia", "FANUC M-20iA"),
    ("fanuc_m20ia10l", "fanuc", ("opw", "m20ia10l"), "m20ia10l", "FANUC M-20iA/10L"),
    ("fanuc_m20ib25", "fanuc", ("opw", "m20ib25"), "m20ib25", "FANUC M-20iB/25"),
    ("staubli_tx2_60", "staubli", ("opw", "tx2_60"), "tx2_60", "Staubli TX2-60"),
    ("staubli_tx2_60l", "staubli", ("opw", "tx2_60l"), "tx2_60l", "Staubli TX2-60L"),
    ("staubli_tx2_90", "staubli", ("opw", "tx2_90"), "tx2_90", "Staubli TX2-90"),
    ("staubli_tx2_90l", "staubli", ("opw", "tx2_90l"), "tx2_90l", "Staubli TX2-90L"),
    ("staubli_tx2_90xl", "staubli", ("opw", "tx2_90xl"), "tx2_90xl", "Staubli TX2-90XL"),
]

COLUMNS = ["name", "vendor", "label", "a1", "a2", "b", "c1", "c2", "c3", "c4", "offsets_deg",
           "signs", "q_min_deg", "q_max_deg", "qd_max_deg_s", "qdd_max_deg_s2", "status",
           "opw_source", "limits_source", "fk_check"]


def _opw_rows(data: Path):
    rows = {}
    with open(data / "opw_parameters.csv", newline="") as f:
        for r in csv.DictReader(f):
            prev = rows.get(r["model"])
            # prefer merged branches / tested examples over pull requests
            if prev is None or (prev["status"] == "unmerged pull request"
                                and r["status"] != "unmerged pull request"):
                rows[r["model"]] = r
    derived = {}
    with open(data / "opw_derived_from_urdf_abb.csv", newline="") as f:
        for r in csv.DictReader(f):
            derived[r["model"]] = r
    return rows, derived


def params_from_row(r: dict) -> OPWParameters:
    g = [float(r[k]) for k in ("a1", "a2", "b", "c1", "c2", "c3", "c4")]
    offsets = tuple(np.radians([float(v) for v in r["offsets_deg"].split()]))
    signs = tuple(int(v) for v in r["sign_corrections"].split())
    return OPWParameters(*g, offsets=offsets, signs=signs)


def check_against_urdf(p: OPWParameters, urdf_joints, num: int = 50, seed: int = 0):
    """Compare the OPW FK with the URDF joint chain at `num` random configurations.

    The URDF chain ends at the sixth link frame, which may differ from the OPW flange frame by a
    constant transform (frame axes, and the flange offset c4 when it sits in a fixed joint that
    the table does not hold). That transform is fixed at q = 0 and must then hold everywhere:
    `T_urdf(q) @ T_off == T_opw(q)`. Returns (max position error m, max rotation error (matrix
    entries), T_off, flange_in_chain).
    """
    joints = arm_joints(urdf_joints)
    lo = np.array([j.lower if j.lower is not None else -np.pi for j in joints])
    hi = np.array([j.upper if j.upper is not None else np.pi for j in joints])
    T_off = np.linalg.inv(chain_fk(joints, np.zeros(6))) @ opw_fk(p, np.zeros(6))
    rng = np.random.default_rng(seed)
    ep = er = 0.0
    for _ in range(num):
        q = rng.uniform(lo, hi)
        Tu = chain_fk(joints, q) @ T_off
        To = opw_fk(p, q)
        ep = max(ep, float(np.abs(Tu[:3, 3] - To[:3, 3]).max()))
        er = max(er, float(np.abs(Tu[:3, :3] - To[:3, :3]).max()))
    flange_in_chain = bool(np.linalg.norm(T_off[:3, 3]) < 1e-9)
    return ep, er, T_off, flange_in_chain


def home_configuration(p: OPWParameters, q_min, q_max) -> np.ndarray:
    """Upper arm vertical, forearm horizontal, flange pointing down (paper angles
    (0, 0, 90, *, 90, *) deg, with q4 = q6 = 0), each joint clipped into its limits."""
    q = p.q_of_paper(np.radians([0.0, 0.0, 90.0, 0.0, 90.0, 0.0]))
    q = (q + np.pi) % (2 * np.pi) - np.pi
    q[3] = q[5] = 0.0
    return np.clip(q, q_min, q_max)


def _fmt(v, nd=4) -> str:
    return " ".join(f"{x:.{nd}f}".rstrip("0").rstrip(".") if "." in f"{x:.{nd}f}" else f"{x}"
                    for x in np.asarray(v, float))


def build(data: Path, out: Path, verbose: bool = True) -> list[dict]:
    opw_rows, derived = _opw_rows(data)
    urdf = load_urdf_joints(data / "urdf_joints.csv")
    rows = []
    for name, vendor, (table, key), urdf_model, label in SELECTION:
        if table == "opw":
            r = opw_rows[key]
            p = params_from_row(r)
            opw_source = f"{r['repo']}@{r['commit']} {r['path']}"
            status = r["status"]
        else:
            r = derived[key]
            p = params_from_row(r)
            opw_source = (f"derived from URDF joint origins ({r['urdf_repo']}@{r['urdf_commit']} "
                          f"{r['urdf_path']}), shared table opw_derived_from_urdf_abb.csv")
            status = "derived from URDF"
            if r.get("caution"):
                print(f"skip {name}: caution: {r['caution']}", file=sys.stderr)
                continue
        joints = arm_joints(urdf[urdf_model])
        ep, er, T_off, in_chain = check_against_urdf(p, urdf[urdf_model])
        if ep > 1e-9 or er > 1e-9:
            print(f"DROP {name}: OPW FK disagrees with URDF chain {urdf_model}: "
                  f"position {ep:.3g} m, rotation {er:.3g}", file=sys.stderr)
            continue
        q_min = np.array([j.lower for j in joints])
        q_max = np.array([j.upper for j in joints])
        qd = np.array([j.velocity for j in joints])
        fk = (f"OPW FK = URDF chain {urdf_model} at 50 random q: max err {max(ep, er):.1e}"
              + ("" if in_chain else "; flange offset c4 not in the URDF joint chain (unchecked)"))
        rows.append({
            "name": name, "vendor": vendor, "label": label,
            "a1": p.a1, "a2": p.a2, "b": p.b, "c1": p.c1, "c2": p.c2, "c3": p.c3, "c4": p.c4,
            "offsets_deg": _fmt(np.degrees(p.offsets), 3), "signs": " ".join(map(str, p.signs)),
            "q_min_deg": _fmt(np.degrees(q_min), 3), "q_max_deg": _fmt(np.degrees(q_max), 3),
            "qd_max_deg_s": _fmt(np.degrees(qd), 3),
            "qdd_max_deg_s2": _fmt(np.degrees(qd) / ACCEL_TIME, 3),
            "status": status, "opw_source": opw_source, "limits_source": joints[0].source,
            "fk_check": fk})
        if verbose:
            print(f"ok   {name}: {fk}", file=sys.stderr)
    tmp = out.with_suffix(".tmp")
    with open(tmp, "w", newline="") as f:
        f.write(f"# robocell robot catalog, generated by robocell.robots.build_catalog from "
                f"../shared/data/robot_kinematics_opw (see docs/robots.md).\n"
                f"# Lengths m, angles deg, speeds deg/s. qdd_max = qd_max / {ACCEL_TIME} s "
                f"(rule, not published).\n")
        w = csv.DictWriter(f, fieldnames=COLUMNS)
        w.writeheader()
        w.writerows(rows)
    tmp.replace(out)
    return rows


if __name__ == "__main__":
    data = Path(sys.argv[1]) if len(sys.argv) > 1 else default_data_dir()
    if data is None:
        sys.exit("data folder not found: pass it or set ROBOCELL_DATA")
    build(data, Path(__file__).with_name("catalog.csv"))
