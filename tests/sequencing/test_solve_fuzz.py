"""Property-based tests of every `robocell solve` reader (issue 26): whatever the file holds,
`robocell.cli.main` ends with exit 0, 1 or 2 (argparse may raise SystemExit), never an
exception, within a few seconds. Files are generated near the real formats (TSPLIB / GTSP-LIB /
SOP text, R||Cmax text and JSON, routing JSON, coordination JSON) with corrupted numbers, counts
and keys, plus arbitrary bytes. All of them together stay within about 30 s."""
import json
import math
import tempfile
import time
from pathlib import Path

import pytest

pytest.importorskip("hypothesis")     # a test dependency (pyproject.toml [test])
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from robocell.cli import main

PER_EXAMPLE_S = 10.0     # the bound for any generated input (kernels compiled first)
SETTINGS = dict(deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                      HealthCheck.function_scoped_fixture],
                derandomize=True)

_DIR = tempfile.mkdtemp(prefix="robocell-fuzz-")


def _run(kind: str, name: str, content, extra=(), timed: bool = True) -> int:
    path = Path(_DIR) / name
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content, encoding="utf-8", errors="surrogatepass")
    t0 = time.perf_counter()
    try:
        code = main(["solve", kind, str(path), "--time-limit", "1", *extra])
    except SystemExit as exc:       # argparse
        code = exc.code
    took = time.perf_counter() - t0
    assert code in (0, 1, 2), code
    assert took < PER_EXAMPLE_S or not timed, f"{took:.1f} s"
    OUTCOMES.setdefault(kind, {}).setdefault(code, 0)
    OUTCOMES[kind][code] += 1
    return code


OUTCOMES: dict = {}      # kind -> exit code -> count (shown by test_outcomes_cover_every_code)


@pytest.fixture(scope="module", autouse=True)
def _warm():
    """Compile/load the solver kernels once, outside the timed examples."""
    tsp = "NAME: w\nTYPE: TSP\nDIMENSION: 4\nEDGE_WEIGHT_TYPE: EUC_2D\nNODE_COORD_SECTION\n" \
          "1 0 0\n2 3 0\n3 0 4\n4 3 4\nEOF\n"
    _run("tsp", "w.tsp", tsp, timed=False)
    _run("mtsp", "w.tsp", tsp, ["--robots", "2"], timed=False)
    _run("coordination", "w.json", json.dumps(
        {"robots": [{"name": "A", "durations": [1, 1]}, {"name": "B", "durations": [1, 1]}],
         "zones": [{"a": "A", "a_segments": [0, 0], "b": "B", "b_segments": [1, 1]}]}), timed=False)


# ------------------------------------------------------------------------------ numbers
wild_float = st.one_of(
    st.integers(-5, 200).map(float),
    st.floats(allow_nan=True, allow_infinity=True, width=64),
    st.sampled_from([0.0, -1.0, 1e308, -1e308, 1e-320, float("nan"), float("inf")]))


def _tok(x) -> str:
    if isinstance(x, float) and math.isfinite(x) and x == int(x) and abs(x) < 1e15:
        return str(int(x))
    return repr(x) if not isinstance(x, str) else x


token = st.one_of(wild_float.map(_tok), st.sampled_from(["x", "-", "1e9999", "", "EOF", "0x10"]))


# ------------------------------------------------------------------------------ TSPLIB text
@st.composite
def tsplib_text(draw):
    clean = draw(st.booleans())       # half the files are valid instances
    kind = draw(st.sampled_from(["TSP", "ATSP", "GTSP", "AGTSP", "SOP"] + ([] if clean else ["CVRP", ""])))
    n = draw(st.integers(2, 7))
    dim = str(n) if clean else draw(st.one_of(st.just(str(n)), st.sampled_from(
        ["0", "-3", "999999999999", "x", "7.5", str(n + 1), str(max(1, n - 1))])))
    etype = draw(st.sampled_from(["EUC_2D", "EXPLICIT", "ATT", "CEIL_2D"] + (
        [] if clean else ["GEO", "EUC_3D", "WEIRD"])))
    if kind == "SOP" and clean:
        etype = "EXPLICIT"
    lines = [f"NAME : fz", f"TYPE : {kind}", f"DIMENSION : {dim}", f"EDGE_WEIGHT_TYPE : {etype}"]
    if etype == "EXPLICIT":
        fmt = "FULL_MATRIX" if clean else draw(st.sampled_from(
            ["FULL_MATRIX", "UPPER_ROW", "LOWER_DIAG_ROW", "BOGUS"]))
        lines.append(f"EDGE_WEIGHT_FORMAT : {fmt}")
        rows = n if clean else draw(st.integers(0, n + 2))
        lines.append("EDGE_WEIGHT_SECTION")
        if kind == "SOP" and draw(st.booleans()):
            lines.append(str(n))
        for i in range(rows):
            if clean:
                vals = ["0" if j == i else str(draw(st.integers(0 if kind != "SOP" or j == n - 1
                                                                 or i == 0 else -1, 30)))
                        for j in range(n)]
            else:
                vals = draw(st.lists(st.one_of(st.integers(-1, 50).map(str), token), min_size=0,
                                     max_size=n + 1))
            lines.append(" ".join(vals))
    else:
        lines.append("NODE_COORD_SECTION")
        count = n if clean else draw(st.integers(0, n + 1))
        for k in range(count):
            if clean:
                coords = [str(draw(st.integers(0, 100))) for _ in range(2)]
                lines.append(" ".join([str(k + 1)] + coords))
                continue
            coords = draw(st.lists(token, min_size=1, max_size=4))
            lines.append(" ".join([str(draw(st.sampled_from([k + 1, k + 1, k + 1, 0, n + 5])))] + coords))
    if clean and kind in ("GTSP", "AGTSP"):
        cut = draw(st.integers(1, n - 1))
        lines += ["GTSP_SETS : 2", "GTSP_SET_SECTION",
                  "1 " + " ".join(str(v) for v in range(1, cut + 1)) + " -1",
                  "2 " + " ".join(str(v) for v in range(cut + 1, n + 1)) + " -1"]
    elif kind in ("GTSP", "AGTSP") or (not clean and draw(st.integers(0, 5)) == 0):
        lines.append(f"GTSP_SETS : {draw(st.integers(0, 4))}")
        lines.append("GTSP_SET_SECTION")
        for s in range(draw(st.integers(0, 4))):
            nodes = draw(st.lists(st.integers(-1, n + 2), max_size=4))
            end = draw(st.sampled_from(["-1", "-1", "", "x"]))
            lines.append(" ".join([str(s + 1)] + [str(v) for v in nodes] + [end]))
    if draw(st.booleans()):
        lines.append("EOF")
    if not clean and draw(st.integers(0, 4)) == 0:      # a stray line somewhere
        pos = draw(st.integers(0, len(lines)))
        lines.insert(pos, draw(st.text(max_size=20)))
    return "\n".join(lines) + "\n"


@settings(max_examples=150, **SETTINGS)
@given(text=tsplib_text(), kind=st.sampled_from(["tsp", "atsp", "gtsp", "sop"]))
def test_tsplib_readers(text, kind):
    _run(kind, f"f.{kind}", text)


@settings(max_examples=60, **SETTINGS)
@given(text=tsplib_text(), robots=st.sampled_from(["1", "2", "3", "0", "-1", "1000000000"]))
def test_mtsp_reader(text, robots):
    _run("mtsp", "f.tsp", text, ["--robots", robots])


@settings(max_examples=60, **SETTINGS)
@given(data=st.binary(max_size=200), kind=st.sampled_from(
    ["tsp", "atsp", "gtsp", "sop", "rcmax", "routing", "coordination", "mtsp"]),
    suffix=st.sampled_from([".txt", ".json"]))
def test_arbitrary_bytes(data, kind, suffix):
    _run(kind, "junk" + suffix, data, ["--robots", "2"] if kind == "mtsp" else [])


# ------------------------------------------------------------------------------ R||Cmax
json_value = st.one_of(wild_float, st.none(), st.booleans(), st.text(max_size=3),
                       st.integers(-3, 10))


def _dumps(obj) -> str:
    return json.dumps(obj, allow_nan=True)


@st.composite
def rcmax_json(draw):
    clean = draw(st.booleans())
    n, m = draw(st.integers(1, 5)), draw(st.integers(1, 4))
    cell = st.integers(0, 20) if clean else st.one_of(st.integers(0, 20), st.none(), json_value)
    times = [[draw(cell) for _ in range(m)] for _ in range(n)]
    if clean:
        return _dumps({"times": times})
    if draw(st.integers(0, 4)) == 0 and times:      # a ragged row
        times[0] = times[0][:-1] or [1, 2, 3]
    data = {"times": times}
    if draw(st.integers(0, 3)) == 0:
        data["alternatives"] = [[draw(st.lists(st.one_of(st.integers(0, 9), json_value), max_size=2))
                                 for _ in range(draw(st.sampled_from([m, m, m + 1])))]
                                for _ in range(draw(st.sampled_from([n, n, n - 1])))]
    if draw(st.booleans()):
        data["conflicts"] = draw(st.lists(st.lists(st.lists(st.integers(-1, 5), max_size=3),
                                                   max_size=2), max_size=3))
    if draw(st.integers(0, 6)) == 0:
        data = draw(st.sampled_from([[], {}, {"times": 3}, {"times": []}, {"times": [[]]}, None]))
    return _dumps(data)


@st.composite
def rcmax_text(draw):
    clean = draw(st.booleans())
    n, m = draw(st.integers(1, 4)), draw(st.integers(1, 3))
    if clean:
        return "\n".join([f"{n} {m} 1", str(m)] + [" ".join(f"{k} {draw(st.integers(1, 50))}"
                                                           for k in range(m)) for _ in range(n)]) + "\n"
    head = draw(st.sampled_from([f"{n} {m} 1", f"{n} {m}", "x y", f"-1 {m} 1", "", f"{n + 2} {m} 1"]))
    lines = [head, str(m)]
    for _ in range(n):
        pairs = []
        for k in range(m):
            mi = draw(st.sampled_from([k, k, -1, m + 1]))
            p = draw(st.one_of(st.integers(-3, 50), token))
            pairs += [str(mi), str(p)]
        if draw(st.integers(0, 5)) == 0:
            pairs = pairs[:-1]
        lines.append(" ".join(pairs))
    return "\n".join(lines) + "\n"


@settings(max_examples=100, **SETTINGS)
@given(text=rcmax_json())
def test_rcmax_json_reader(text):
    _run("rcmax", "f.json", text)


@settings(max_examples=80, **SETTINGS)
@given(text=rcmax_text())
def test_rcmax_text_reader(text):
    _run("rcmax", "f.txt", text)


# ------------------------------------------------------------------------------ routing
@st.composite
def routing_json(draw):
    if draw(st.booleans()):           # a valid instance
        R, k = draw(st.integers(1, 3)), draw(st.integers(2, 5))
        robots = [{"name": f"R{r + 1}", "start": 0,
                   "cost": [[0 if i == j else draw(st.integers(1, 9)) for j in range(k)]
                            for i in range(k)]} for r in range(R)]
        tasks = [{"name": f"T{i}", "alternatives": {"R1": [draw(st.integers(1, k - 1))]},
                  "process_time": draw(st.integers(0, 3))} for i in range(draw(st.integers(1, 4)))]
        data = {"robots": robots, "tasks": tasks}
        if len(tasks) > 1 and draw(st.booleans()):
            data["precedences"] = [["T0", "T1"]] + ([["T1", "T0"]] if draw(st.booleans()) else [])
        return _dumps(data)
    R = draw(st.integers(1, 3))
    robots = []
    for r in range(R):
        k = draw(st.integers(1, 4))
        cost = [[draw(st.one_of(st.integers(0, 9), json_value)) for _ in range(draw(st.sampled_from([k, k, k - 1 or 1])))]
                for _ in range(k)]
        robots.append({"name": f"R{r + 1}", "start": draw(st.one_of(st.integers(-1, 4), json_value)),
                       "cost": cost})
    tasks = []
    for i in range(draw(st.integers(0, 4))):
        alts = {f"R{r + 1}": draw(st.lists(st.one_of(st.integers(-1, 4), json_value), max_size=2))
                for r in range(R) if draw(st.booleans())}
        if draw(st.integers(0, 6)) == 0:
            alts = draw(st.sampled_from([[], "R1", {"R9": [1]}, {"R1": 3}]))
        t = {"name": f"T{i}", "alternatives": alts}
        if draw(st.booleans()):
            t["process_time"] = draw(st.one_of(json_value, st.dictionaries(
                st.sampled_from(["R1", "R2", "R3"]), json_value, max_size=2)))
        tasks.append(t)
    data = {"robots": robots, "tasks": tasks}
    if tasks and draw(st.booleans()):
        names = [t["name"] for t in tasks] + ["nope", 0, 7, None]
        data["precedences"] = draw(st.lists(st.lists(st.sampled_from(names), min_size=0, max_size=3),
                                            max_size=4))
    if draw(st.booleans()):
        data["closed"] = draw(json_value)
    if draw(st.integers(0, 8)) == 0:
        data = draw(st.sampled_from([[], {}, {"robots": []}, {"robots": [{}], "tasks": []},
                                     {"robots": "R1", "tasks": {}}]))
    return _dumps(data)


@settings(max_examples=50, **SETTINGS)
@given(text=routing_json(), method=st.sampled_from(["auto", "heuristic", "bnb"]))
def test_routing_reader(text, method):
    _run("routing", "f.json", text, ["--method", method])


# ------------------------------------------------------------------------------ coordination
@st.composite
def coordination_json(draw):
    if draw(st.booleans()):           # a valid instance
        R = draw(st.integers(2, 3))
        k = [draw(st.integers(1, 4)) for _ in range(R)]
        robots = [{"name": f"R{r + 1}", "durations": [draw(st.integers(1, 5)) * 0.5 for _ in range(k[r])]}
                  for r in range(R)]
        zones = []
        for _ in range(draw(st.integers(0, 3))):
            a, b = draw(st.permutations(range(R)))[:2]
            fa, fb = draw(st.integers(0, k[a] - 1)), draw(st.integers(0, k[b] - 1))
            z = {"a": f"R{a + 1}", "a_segments": [fa, draw(st.integers(fa, k[a] - 1))],
                 "b": f"R{b + 1}", "b_segments": [fb, draw(st.integers(fb, k[b] - 1))]}
            if draw(st.integers(0, 3)) == 0:
                z["first"] = z[draw(st.sampled_from("ab"))]
            zones.append(z)
        return _dumps({"robots": robots, "zones": zones})
    R = draw(st.integers(1, 3))
    robots = [{"name": draw(st.sampled_from([f"R{r + 1}", f"R{r + 1}", "R1", ""])),
               "durations": draw(st.lists(st.one_of(st.floats(0.1, 3.0), json_value), min_size=0,
                                          max_size=4))} for r in range(R)]
    zones = []
    for _ in range(draw(st.integers(0, 4))):
        z = {"a": draw(st.sampled_from(["R1", "R2", "R3", "R9"])),
             "a_segments": draw(st.lists(st.one_of(st.integers(-1, 4), json_value), max_size=3)),
             "b": draw(st.sampled_from(["R1", "R2", "R3"])),
             "b_segments": draw(st.lists(st.one_of(st.integers(-1, 4), json_value), max_size=3))}
        if draw(st.booleans()):
            z["first"] = draw(st.one_of(st.sampled_from(["R1", "R2", "R9"]), json_value))
        zones.append(z)
    data = {"robots": robots, "zones": zones}
    if draw(st.integers(0, 8)) == 0:
        data = draw(st.sampled_from([[], {}, {"robots": {}}, {"robots": [1], "zones": 3}]))
    return _dumps(data)


@settings(max_examples=100, **SETTINGS)
@given(text=coordination_json(), method=st.sampled_from(["bnb", "milp", "pair"]))
def test_coordination_reader(text, method):
    _run("coordination", "f.json", text, ["--method", method])


@pytest.mark.parametrize("limit", ["inf", "nan", "0", "-5", "1e400"])
@pytest.mark.parametrize("kind", ["tsp", "atsp", "gtsp", "sop", "rcmax", "mtsp", "routing",
                                  "coordination"])
def test_time_limit_refused_everywhere(kind, limit, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["solve", kind, "f", "--time-limit", limit] + (["--robots", "2"] if kind == "mtsp" else []))
    assert exc.value.code == 2
    assert "--time-limit" in capsys.readouterr().err


def test_outcomes_cover_every_code():
    """(after the generated tests) the generators reach solved instances, not only errors."""
    if not OUTCOMES:
        pytest.skip("the generated tests did not run")
    print(OUTCOMES)
    solved = sum(c.get(0, 0) for c in OUTCOMES.values())
    refused = sum(c.get(2, 0) for c in OUTCOMES.values())
    assert solved > 20 and refused > 20, OUTCOMES
