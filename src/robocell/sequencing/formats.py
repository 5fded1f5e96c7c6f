"""Readers for TSPLIB (.tsp, .atsp, .sop), GTSP-LIB (.gtsp, GTSP and AGTSP) and SOPLIB2006 files.

Distances follow the TSPLIB95 rules (Reinelt 1991) so objectives compare with published values:
EUC_2D nint(d), CEIL_2D ceil(d), ATT pseudo-Euclidean, GEO (truncated degrees, RRR = 6378.388,
as LKH/Concorde), GEOM (LKH's exact-sphere variant), MAN_2D, MAX_2D, EUC_3D; EXPLICIT in FULL_MATRIX,
UPPER/LOWER(_DIAG)_ROW/COL. Header lines may be ``KEY : VALUE`` or ``KEY VALUE`` (GTSP-LIB writes
``TYPE  AGTSP``). Node numbers in files are 1-based; ``ProblemFile.labels[i]`` is the file's number of
node index i.

Problem conventions produced:
* TSP/ATSP: singleton clusters, closed tour.
* GTSP/AGTSP: clusters from GTSP_SET_SECTION, closed tour.
* SOP (TSPLIB and SOPLIB2006 files): open path from node 1 to node n; entry -1 at (i, j) means j
  must precede i. Objective = sum of arc costs along the path.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from robocell.errors import StationError
from robocell.files import read_input
from robocell.sequencing.problem import GTSPProblem

MAX_NODES = 6000   # dense float64 matrix of 288 MB; larger files are refused with a clear error
MAX_COORD_NODES = 2_000_000   # coordinate files solved without a matrix (large): about 1 GB of work arrays

SECTIONS = {"NODE_COORD_SECTION", "EDGE_WEIGHT_SECTION", "GTSP_SET_SECTION", "DISPLAY_DATA_SECTION",
            "FIXED_EDGES_SECTION", "DEPOT_SECTION", "DEMAND_SECTION", "TOUR_SECTION",
            "GTSP_SET_ORDERING", "START_GROUP_SECTION"}
KIND_OF_TYPE = {"TSP": "tsp", "ATSP": "atsp", "GTSP": "gtsp", "AGTSP": "gtsp", "SOP": "sop"}
_KEY_RE = re.compile(r"^([A-Z_]+[A-Z0-9_]*)\s*(?::\s*(.*)|\s+(.*)|)$")


@dataclass(frozen=True)
class ProblemFile:
    """A problem read from a file: the GTSPProblem plus the file's node numbers and header."""

    path: str
    name: str
    kind: str                 # "tsp" | "atsp" | "gtsp" | "sop"
    problem: GTSPProblem
    labels: np.ndarray        # (n,) file node number of each node index
    header: dict

    def tour_labels(self, tour) -> list[int]:
        return [int(self.labels[v]) for v in tour]


def _err(path, msg, key=None, value=None, fix=None):
    return StationError(msg, file=str(path), key=key, value=value, fix=fix)


def _tokens(lines, path, start, numeric=True):
    """Numbers from line index ``start`` up to the next keyword line: (values, line numbers, end)."""
    vals, lnos = [], []
    i = start
    while i < len(lines):
        s = lines[i].strip()
        if s and (s[0].isalpha()):
            break
        for tok in s.split():
            try:
                vals.append(float(tok))
            except ValueError:
                raise _err(path, "not a number", key=f"line {i + 1}", value=tok,
                           fix="section data must be numbers") from None
            lnos.append(i + 1)
        i += 1
    return vals, lnos, i


def _nint(x):
    return np.floor(x + 0.5)


def _coord_matrix(path, etype, xy):
    x, y = xy[:, 0], xy[:, 1]
    dx = x[:, None] - x[None, :]
    dy = y[:, None] - y[None, :]
    if etype == "EUC_2D":
        return _nint(np.sqrt(dx * dx + dy * dy))
    if etype == "EUC_3D":
        dz = xy[:, 2][:, None] - xy[:, 2][None, :]
        return _nint(np.sqrt(dx * dx + dy * dy + dz * dz))
    if etype == "CEIL_2D":
        return np.ceil(np.sqrt(dx * dx + dy * dy))
    if etype == "MAN_2D":
        return _nint(np.abs(dx) + np.abs(dy))
    if etype == "MAX_2D":
        return np.maximum(_nint(np.abs(dx)), _nint(np.abs(dy)))
    if etype == "ATT":
        r = np.sqrt((dx * dx + dy * dy) / 10.0)
        t = _nint(r)
        return np.where(t < r, t + 1, t)
    if etype == "GEO":
        PI = 3.141592
        deg = np.trunc(xy[:, :2])
        mins = xy[:, :2] - deg
        rad = PI * (deg + 5.0 * mins / 3.0) / 180.0
        lat, lon = rad[:, 0], rad[:, 1]
        RRR = 6378.388
        q1 = np.cos(lon[:, None] - lon[None, :])
        q2 = np.cos(lat[:, None] - lat[None, :])
        q3 = np.cos(lat[:, None] + lat[None, :])
        arg = np.clip(0.5 * ((1.0 + q1) * q2 - (1.0 - q1) * q3), -1.0, 1.0)
        d = np.trunc(RRR * np.arccos(arg) + 1.0)
        np.fill_diagonal(d, 0.0)
        return d
    if etype == "GEOM":
        lat = math.pi * (xy[:, 0] / 180.0)
        lon = math.pi * (xy[:, 1] / 180.0)
        dl = lon[:, None] - lon[None, :]
        q1 = np.cos(lat[None, :]) * np.sin(dl)
        q3 = np.sin(dl / 2.0)
        q4 = np.cos(dl / 2.0)
        la, lb = lat[:, None], lat[None, :]
        q2 = np.sin(la - lb) * q4 * q4 - np.sin(la + lb) * q3 * q3
        q5 = np.cos(la - lb) * q4 * q4 - np.cos(la + lb) * q3 * q3
        d = np.trunc(6378388.0 * np.arctan2(np.sqrt(q1 * q1 + q2 * q2), q5) + 1.0)
        np.fill_diagonal(d, 0.0)
        return d
    raise _err(path, "unsupported EDGE_WEIGHT_TYPE", key="EDGE_WEIGHT_TYPE", value=etype,
               fix="use EUC_2D, EUC_3D, CEIL_2D, MAN_2D, MAX_2D, ATT, GEO, GEOM or EXPLICIT")


def _explicit_matrix(path, fmt, n, w, line):
    counts = {"FULL_MATRIX": n * n, "UPPER_ROW": n * (n - 1) // 2, "LOWER_ROW": n * (n - 1) // 2,
              "UPPER_DIAG_ROW": n * (n + 1) // 2, "LOWER_DIAG_ROW": n * (n + 1) // 2}
    alias = {"UPPER_COL": "LOWER_ROW", "LOWER_COL": "UPPER_ROW", "UPPER_DIAG_COL": "LOWER_DIAG_ROW",
             "LOWER_DIAG_COL": "UPPER_DIAG_ROW"}
    fmt = alias.get(fmt, fmt)
    if fmt not in counts:
        raise _err(path, "unsupported EDGE_WEIGHT_FORMAT", key="EDGE_WEIGHT_FORMAT", value=fmt,
                   fix="use FULL_MATRIX, UPPER_ROW, LOWER_ROW, UPPER_DIAG_ROW, LOWER_DIAG_ROW "
                       "(or the _COL forms)")
    need = counts[fmt]
    if len(w) != need:
        m = math.isqrt(len(w) - 1) if len(w) > 1 else 0
        hint = (f"; the section starts with dimension {int(w[0])} and holds a {m} x {m} matrix"
                if fmt == "FULL_MATRIX" and m * m + 1 == len(w) and w[0] == m else "")
        raise _err(path, f"EDGE_WEIGHT_SECTION has {len(w)} numbers, {fmt} with DIMENSION {n} "
                   f"needs {need}" + (f" ({n} rows of {n})" if fmt == "FULL_MATRIX" else "") + hint,
                   key=f"line {line}", fix="make DIMENSION and the matrix agree")
    w = np.asarray(w[:need], dtype=np.float64)
    if fmt == "FULL_MATRIX":
        return w.reshape(n, n)
    M = np.zeros((n, n))
    if fmt == "UPPER_ROW":
        idx = np.triu_indices(n, 1)
    elif fmt == "LOWER_ROW":
        idx = np.tril_indices(n, -1)
    elif fmt == "UPPER_DIAG_ROW":
        idx = np.triu_indices(n, 0)
    else:
        idx = np.tril_indices(n, 0)
    M[idx] = w
    return M + M.T - np.diag(np.diag(M))


def read_problem(path, kind: str | None = None, *, allow_large: bool = False,
                 prefer_coords=None) -> ProblemFile:
    """Read a TSPLIB / GTSP-LIB / SOP file. ``kind`` (tsp/atsp/gtsp/sop) overrides the TYPE.

    Files with more than MAX_NODES nodes are refused (StationError) unless ``allow_large``: then a
    coordinate-based TSP/GTSP file gives a ``large.CoordProblem`` (coordinates, no matrix; solved
    by ``large.solve_large``) and any other large file still a clear error. With ``allow_large``,
    ``prefer_coords(n, m)`` (nodes, clusters) -> bool also gives a CoordProblem for smaller
    coordinate TSP/GTSP files when it returns True (the CLI: when `large` would be used anyway, so
    the n x n matrix is not built)."""
    path = Path(path)
    text = read_input(path, errors="replace")
    lines = text.splitlines()
    header: dict[str, str] = {}
    data: dict[str, tuple] = {}
    i = 0
    while i < len(lines):
        s = lines[i].strip()
        if not s:
            i += 1
            continue
        if s == "EOF":
            break
        mt = _KEY_RE.match(s)
        key = s.split(":")[0].split()[0].upper() if s[0].isalpha() else None
        if key in SECTIONS or (mt and mt.group(1) in SECTIONS):
            key = key if key in SECTIONS else mt.group(1)
            vals, lnos, j = _tokens(lines, path, i + 1)
            data[key] = (vals, lnos, i + 1)
            i = j
            continue
        if mt is None:
            raise _err(path, "cannot parse line", key=f"line {i + 1}", value=s[:60],
                       fix="header lines are 'KEY : VALUE'")
        val = (mt.group(2) if mt.group(2) is not None else (mt.group(3) or "")).strip()
        header[mt.group(1)] = val
        i += 1
    name = header.get("NAME", path.stem)
    ftype = header.get("TYPE", "").split()[0].upper() if header.get("TYPE") else ""
    if kind is None:
        if ftype not in KIND_OF_TYPE:
            raise _err(path, "unknown or missing TYPE", key="TYPE", value=header.get("TYPE"),
                       fix="TYPE must be TSP, ATSP, GTSP, AGTSP or SOP")
        kind = KIND_OF_TYPE[ftype]
        if "GTSP_SET_SECTION" in data:
            kind = "gtsp"          # some GTSP-LIB files say TYPE : TSP but carry sets
    if kind not in ("tsp", "atsp", "gtsp", "sop"):
        raise _err(path, "unknown problem kind", value=kind, fix="use tsp, atsp, gtsp or sop")
    try:
        n = int(header["DIMENSION"])
    except KeyError:
        raise _err(path, "missing DIMENSION", key="DIMENSION", fix="add 'DIMENSION : n'") from None
    except ValueError:
        raise _err(path, "DIMENSION is not an integer", key="DIMENSION",
                   value=header["DIMENSION"], fix="give the number of nodes") from None
    if n < 1:
        raise _err(path, "DIMENSION must be positive", key="DIMENSION", value=n)
    if n > MAX_COORD_NODES:
        raise _err(path, f"{n} nodes is beyond the limit of {MAX_COORD_NODES} nodes (even without "
                   f"a distance matrix, the search needs memory and time per node)",
                   key="DIMENSION", value=n, fix="give a smaller instance")
    if "NODE_COORD_SECTION" in data and len(data["NODE_COORD_SECTION"][0]) < n:   # before any n-sized array
        raise _err(path, f"DIMENSION {n} but NODE_COORD_SECTION has "
                   f"{len(data['NODE_COORD_SECTION'][0])} numbers (one line 'node x y' per node)",
                   key=f"line {data['NODE_COORD_SECTION'][2]}", fix="make DIMENSION the number of nodes")
    etype = header.get("EDGE_WEIGHT_TYPE", "").upper()
    large = n > MAX_NODES
    if large:
        from robocell.sequencing.large import MODES
        gb = n * n * 8 / 1e9
        if not allow_large:
            raise _err(path, f"{n} nodes is beyond the dense-matrix limit of {MAX_NODES} nodes "
                       f"({gb:.1f} GB)", key="DIMENSION", value=n,
                       fix="use `robocell solve` (coordinate files of any size) or "
                           "read_problem(..., allow_large=True)")
        if etype not in MODES or kind == "sop":
            raise _err(path, f"{n} nodes with EDGE_WEIGHT_TYPE {etype or '-'} needs a dense "
                       f"matrix of {gb:.1f} GB (the limit is {MAX_NODES} nodes)",
                       key="EDGE_WEIGHT_TYPE", value=etype or None,
                       fix="files above the limit must give coordinates (EUC_2D, CEIL_2D, ATT, "
                           "MAN_2D, MAX_2D, GEO, EUC_3D) and be TSP or GTSP")
    labels = np.arange(1, n + 1, dtype=np.int64)
    if etype == "EXPLICIT":
        if "EDGE_WEIGHT_SECTION" not in data:
            raise _err(path, "EDGE_WEIGHT_TYPE EXPLICIT but no EDGE_WEIGHT_SECTION",
                       key="EDGE_WEIGHT_SECTION", fix="add the matrix")
        w, lnos, line = data["EDGE_WEIGHT_SECTION"]
        fmt = header.get("EDGE_WEIGHT_FORMAT", "").split()[0].upper() if header.get(
            "EDGE_WEIGHT_FORMAT") else ""
        if kind == "sop" and len(w) == n * n + 1 and int(w[0]) == n:
            w = w[1:]              # TSPLIB SOP files repeat the dimension first
        cost = _explicit_matrix(path, fmt, n, w, line)
    elif etype:
        if "NODE_COORD_SECTION" not in data:
            raise _err(path, f"EDGE_WEIGHT_TYPE {etype} needs a NODE_COORD_SECTION",
                       key="NODE_COORD_SECTION", fix="add the coordinates")
        vals, lnos, line = data["NODE_COORD_SECTION"]
        dim = 4 if etype == "EUC_3D" else 3
        if len(vals) != n * dim:
            raise _err(path, f"NODE_COORD_SECTION has {len(vals)} numbers, expected {n} lines "
                       f"of {dim} (node x y{' z' if dim == 4 else ''})", key=f"line {line}",
                       fix="check DIMENSION and the coordinates")
        arr = np.asarray(vals).reshape(n, dim)
        labels = arr[:, 0].astype(np.int64)
        if len(set(labels.tolist())) != n:
            raise _err(path, "duplicate node numbers in NODE_COORD_SECTION", key=f"line {line}")
        cost = None            # built after the sets, unless the coordinates are kept
    else:
        raise _err(path, "missing EDGE_WEIGHT_TYPE", key="EDGE_WEIGHT_TYPE",
                   fix="add e.g. 'EDGE_WEIGHT_TYPE : EUC_2D'")
    index_of = {int(lab): k for k, lab in enumerate(labels)}
    precedences = []
    start, closed = None, True
    if kind == "gtsp":
        if "GTSP_SET_SECTION" not in data:
            raise _err(path, "GTSP file without GTSP_SET_SECTION", key="GTSP_SET_SECTION",
                       fix="add the sets: 'id node ... -1' per line")
        vals, lnos, line = data["GTSP_SET_SECTION"]
        clusters, cur, expect_id = [], None, True
        for v, ln in zip(vals, lnos):
            if expect_id:
                cur, expect_id = [], False
                continue
            if v == -1:
                clusters.append(cur)
                expect_id = True
                continue
            if int(v) not in index_of:
                raise _err(path, "unknown node in GTSP_SET_SECTION", key=f"line {ln}", value=int(v),
                           fix=f"nodes are numbered as in the file (1..{n})")
            cur.append(index_of[int(v)])
        if not expect_id:
            raise _err(path, "GTSP_SET_SECTION: last set is not terminated by -1",
                       key=f"line {lnos[-1] if lnos else line}", fix="end every set with -1")
        m_decl = header.get("GTSP_SETS")
        if m_decl is not None and m_decl.strip().isdigit() and int(m_decl) != len(clusters):
            raise _err(path, f"GTSP_SETS says {m_decl} but GTSP_SET_SECTION has {len(clusters)} "
                       "sets", key="GTSP_SETS", fix="make them agree")
    else:
        clusters = [[k] for k in range(n)]
    if etype != "EXPLICIT" and not large:
        from robocell.sequencing.large import MODES
        if (allow_large and prefer_coords is not None and etype in MODES and kind != "sop"
                and prefer_coords(n, len(clusters))):
            large = True
        else:
            cost = _coord_matrix(path, etype, arr[:, 1:])
    if large:
        from robocell.sequencing.large import CoordProblem
        try:
            problem = CoordProblem(arr[:, 1:], etype, clusters, name=name)
        except StationError as exc:
            raise _err(path, str(exc)) from None
        return ProblemFile(str(path), name, kind, problem, labels, header)
    if kind == "sop":
        neg = cost == -1
        np.fill_diagonal(neg, False)
        jj, ii = np.nonzero(neg.T)          # cost[i, j] == -1: j before i
        precedences = list(zip(jj.tolist(), ii.tolist()))
        precedences += [(k, n - 1) for k in range(n - 1)]
        cost = np.where(neg, 0.0, cost)
        start, closed = 0, False
    if np.any(cost[~np.eye(n, dtype=bool)] < 0):
        raise _err(path, "negative arc costs", key="EDGE_WEIGHT_SECTION",
                   value=float(cost[~np.eye(n, dtype=bool)].min()),
                   fix="costs must be >= 0 (-1 is only meaningful in SOP files)")
    try:
        problem = GTSPProblem(cost, clusters, precedences=precedences, start_cluster=start,
                              closed=closed, name=name)
        problem.precedence_closure()
    except StationError as exc:
        raise _err(path, str(exc)) from None
    return ProblemFile(str(path), name, kind, problem, labels, header)
