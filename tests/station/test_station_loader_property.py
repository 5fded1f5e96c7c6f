"""Property-based test of the station loader (issue 26): generated mutations of a valid
document (NaN, inf, huge numbers, strings, booleans, empty lists, deep nesting, unknown keys)
end in a loaded station or one StationError line, each within seconds."""
from __future__ import annotations

import copy
import json
import math
import time

import pytest
import yaml

from robocell.errors import StationError
from robocell.station import builtin
from robocell.station.io import load_station

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

_BASE = builtin.builtin_document("cell-2r")
_BAD_VALUES = st.one_of(
    st.just(math.nan), st.just(math.inf), st.just(-math.inf), st.just(1e308), st.just(-1e308),
    st.just(True), st.just(False), st.just(None), st.just("0.02"), st.just(""), st.just("é∂"),
    st.just([]), st.just({}), st.just([[[[[[1]]]]]]), st.integers(-10 ** 30, 10 ** 30),
    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=20),
    st.lists(st.floats(), max_size=8), st.just(1e-9), st.just(0), st.just(-1))


def _paths(doc, prefix=()):
    out = [prefix]
    if isinstance(doc, dict):
        for k, v in doc.items():
            out.extend(_paths(v, prefix + (k,)))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            out.extend(_paths(v, prefix + (i,)))
    return out


_ALL_PATHS = [p for p in _paths(_BASE) if p]


@st.composite
def _mutated(draw):
    doc = copy.deepcopy(_BASE)
    for _ in range(draw(st.integers(1, 4))):
        path = draw(st.sampled_from(_ALL_PATHS))
        cur = doc
        try:
            for k in path[:-1]:
                cur = cur[k]
            value = draw(_BAD_VALUES)
            if draw(st.booleans()) and isinstance(cur, dict):
                cur[draw(st.sampled_from(["kind", "extra", path[-1]]))] = value
            else:
                cur[path[-1]] = value
        except (KeyError, IndexError, TypeError):
            continue
    return doc


@settings(max_examples=300, deadline=5000, suppress_health_check=[HealthCheck.too_slow],
          derandomize=True)
@given(doc=_mutated(), as_json=st.booleans())
def test_loader_property(tmp_path_factory, doc, as_json):
    """Any mutation of a valid document: a loaded station or a StationError, within seconds."""
    folder = tmp_path_factory.mktemp("p")
    if as_json:
        f = folder / "s.json"
        f.write_text(json.dumps(doc, allow_nan=True))
    else:
        f = folder / "s.yaml"
        f.write_text(yaml.safe_dump(doc, allow_unicode=True))
    t = time.perf_counter()
    try:
        load_station(f)
    except StationError as exc:
        assert "\n" not in str(exc) and len(str(exc)) < 2000
    assert time.perf_counter() - t < 5
