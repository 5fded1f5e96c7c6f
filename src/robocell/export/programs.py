"""Robot programs from a plan dict: ABB RAPID, KUKA KRL, and the PLC interlock table.

    export_programs(plan, out_dir) -> dict[str, Path]     DIR/programs/<robot>.mod, .src,
                                                           interlocks.csv (atomic writes)
    rapid_module(plan, robot) -> str      parse_rapid(text) -> ProgramText
    krl_program(plan, robot) -> str       parse_krl(text) -> ProgramText
    interlock_table(plan) -> str          parse_interlocks(text) -> list[dict]

Every program is the robot's segments in order; at each via-point (before segment k) it first
sets the signals due after segment k-1, then waits for the signals due before segment k, then
runs segment k.  A motion is one joint move to ``q_end`` (one move per waypoint first when the
segment has ``waypoints``; the planned time is split over the pieces in proportion to their
largest joint displacement).  A process segment calls the process routine for its planned time.
Signal ``SIGnn`` (the plan's name) is output ``do_SIGnn`` / ``$OUT[n]`` of the robot that sets it
and input ``di_SIGnn`` / ``$IN[n]`` of the robot that waits for it, ``n = io_base + position of
the signal in plan["sync_points"]``; the PLC copies the output to the input (interlocks.csv).
Documented for users in docs/programs.md.

The parsers read back only what the exporters write (they are for round-trip tests and for
checking an exported program against its plan); they raise ValueError on anything else.
"""
from __future__ import annotations

import csv
import io
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from robocell.export.plan import atomic_write_text

DEG = 180.0 / math.pi
IO_BASE = 1


@dataclass
class ProgramText:
    """A parsed program: its name and the timed steps in program order.

    steps: ("move", q in rad (tuple), seconds) | ("process", task, seconds) | ("set", signal)
    | ("wait", signal)."""

    name: str
    home: tuple | None = None
    steps: list = field(default_factory=list)
    signals: dict = field(default_factory=dict)      # signal -> io number (KRL)


def identifier(name: str, prefix: str = "x") -> str:
    """A RAPID/KRL identifier from a name: letters, digits, underscore; starts with a letter;
    at most 24 characters (KRL's limit; RAPID allows 32)."""
    s = re.sub(r"[^A-Za-z0-9_]", "_", str(name))
    if not s or not s[0].isalpha():
        s = prefix + s
    return s[:24]


def _robot(plan, name):
    for r in plan["robots"]:
        if r["name"] == name:
            return r
    raise ValueError(f"plan has no robot {name!r}; robots: {[r['name'] for r in plan['robots']]}")


def signal_numbers(plan, io_base: int = IO_BASE) -> dict:
    """signal name -> I/O number used in KRL and the PLC table."""
    return {p["signal"]: io_base + k for k, p in enumerate(plan.get("sync_points", []))}


def motion_pieces(seg) -> list[tuple[list, float]]:
    """(target q, seconds) of each joint move of a motion segment (waypoints, then q_end)."""
    pts = [seg["q_start"]] + list(seg.get("waypoints") or []) + [seg["q_end"]]
    pts = np.asarray(pts, dtype=float)
    dist = np.abs(np.diff(pts, axis=0)).max(axis=1)
    T = float(seg["duration"])
    share = dist / dist.sum() if dist.sum() > 0 else np.full(len(dist), 1.0 / len(dist))
    return [(list(pts[k + 1]), float(T * share[k])) for k in range(len(dist))]


def program_steps(plan, name) -> list[tuple]:
    """The robot's program as steps (see ProgramText), from its segments and ``sync`` list."""
    r = _robot(plan, name)
    segs = r["segments"]
    sets = {}
    waits = {}
    for e in r.get("sync", []):
        if e["kind"] == "signal":
            sets.setdefault(e["segment"] + 1, []).append(e["signal"])
        else:
            waits.setdefault(e["segment"], []).append(e["signal"])
    steps = []
    for v in range(len(segs) + 1):
        steps += [("set", s) for s in sorted(sets.get(v, []))]
        steps += [("wait", s) for s in sorted(waits.get(v, []))]
        if v == len(segs):
            break
        seg = segs[v]
        if seg["kind"] == "process":
            steps.append(("process", seg.get("task") or f"segment{v}", float(seg["duration"])))
        else:
            for q, t in motion_pieces(seg):
                steps.append(("move", tuple(q), t, v))
    return steps


def _deg(q):
    return ", ".join(f"{x * DEG:.6f}" for x in q)


# --------------------------------------------------------------------------------------------
# ABB RAPID

def _station_label(plan):
    from robocell.export.plan import station_label
    return station_label(plan)


def rapid_module(plan, name, *, tool: str = "tool0", home_speed: str = "v500") -> str:
    """ABB RAPID module of one robot (MoveAbsJ with \\T:= planned time, SetDO/WaitDI)."""
    r = _robot(plan, name)
    mod = identifier(name, "R")
    steps = program_steps(plan, name)
    lines = [f"MODULE {mod}",
             f"  ! robocell {plan.get('robocell_version', '')} program of robot {name} "
             f"({r.get('model', '')}), station {_station_label(plan)}",
             "  ! joint targets in degrees; every move is timed (\\T:=) and ends exactly (fine).",
             "  ! interlocks: SetDO do_<signal>, 1 after a segment; WaitDI di_<signal>, 1 before one;",
             "  ! the PLC copies each do_ signal to the waiting robot's di_ input (interlocks.csv)",
             "  ! and resets all of them before the robots start a cycle together."]
    home = r.get("home") or r["segments"][0]["q_start"]
    ext = "[9E9, 9E9, 9E9, 9E9, 9E9, 9E9]"
    lines.append(f"  CONST jointtarget jt_home := [[{_deg(home)}], {ext}];")
    targets = []
    counts = {}
    for st in steps:
        if st[0] == "move":
            v = st[3]
            counts[v] = counts.get(v, 0) + 1
            targets.append(f"jt_s{v:03d}_{counts[v]}")
    for tname, st in zip(targets, [s for s in steps if s[0] == "move"]):
        lines.append(f"  CONST jointtarget {tname} := [[{_deg(st[1])}], {ext}];")
    outputs = sorted({e["signal"] for e in r.get("sync", []) if e["kind"] == "signal"})
    lines += ["", "  PROC main()"]
    lines += [f"    SetDO do_{identifier(s)}, 0;" for s in outputs]
    lines.append(f"    MoveAbsJ jt_home, {home_speed}, fine, {tool};")
    lines.append("    ! cycle start")
    tgt = iter(targets)
    last_v = None
    for st in steps:
        if st[0] == "move":
            if st[3] != last_v:
                lines.append(f"    ! segment {st[3]}: motion")
                last_v = st[3]
            lines.append(f"    MoveAbsJ {next(tgt)}, v1000\\T:={st[2]:.6f}, fine, {tool};")
        elif st[0] == "process":
            last_v = None
            task = str(st[1]).replace('"', "'")[:80]          # RAPID string: no quotes, <= 80
            lines.append(f'    ProcessTask "{task}", {st[2]:.6f};')
        elif st[0] == "set":
            last_v = None
            lines.append(f"    SetDO do_{identifier(st[1])}, 1;")
        else:
            last_v = None
            lines.append(f"    WaitDI di_{identifier(st[1])}, 1;")
    lines += ["  ENDPROC", "",
              "  PROC ProcessTask(string taskName, num processTime)",
              "    ! replace with the process routine (e.g. the stud welding call of taskName);",
              "    ! it keeps the planned process time",
              "    WaitTime processTime;",
              "  ENDPROC",
              "ENDMODULE", ""]
    return "\n".join(lines)


_RE_JT = re.compile(r"^CONST jointtarget (\w+) := \[\[([^\]]*)\], \[[^\]]*\]\];$")
_RE_MOVE = re.compile(r"^MoveAbsJ (\w+), v\d+(?:\\T:=([0-9.eE+-]+))?, fine, \w+;$")


def parse_rapid(text: str) -> ProgramText:
    """Read back a module written by :func:`rapid_module`."""
    targets = {}
    prog = None
    in_main = False
    seen_home = False
    for raw in text.splitlines():
        line = raw.strip()
        if not line or line.startswith("!"):
            continue
        if line.startswith("MODULE "):
            prog = ProgramText(line.split()[1])
            continue
        if prog is None:
            raise ValueError(f"RAPID: expected MODULE, got {line!r}")
        m = _RE_JT.match(line)
        if m:
            targets[m.group(1)] = tuple(float(x) / DEG for x in m.group(2).split(","))
            continue
        if line == "PROC main()":
            in_main = True
            continue
        if line == "ENDPROC":
            in_main = False
            continue
        if not in_main:
            continue
        m = _RE_MOVE.match(line)
        if m:
            if m.group(2) is None:
                if seen_home:
                    raise ValueError(f"RAPID: untimed move after home: {line!r}")
                prog.home = targets[m.group(1)]
                seen_home = True
            else:
                prog.steps.append(("move", targets[m.group(1)], float(m.group(2))))
            continue
        m = re.match(r'^ProcessTask "([^"]*)", ([0-9.eE+-]+);$', line)
        if m:
            prog.steps.append(("process", m.group(1), float(m.group(2))))
            continue
        m = re.match(r"^SetDO do_(\w+), ([01]);$", line)
        if m:
            if m.group(2) == "1":
                prog.steps.append(("set", m.group(1)))
            elif seen_home:
                raise ValueError(f"RAPID: signal reset inside the cycle: {line!r}")
            continue
        m = re.match(r"^WaitDI di_(\w+), 1;$", line)
        if m:
            prog.steps.append(("wait", m.group(1)))
            continue
        raise ValueError(f"RAPID: unexpected instruction {line!r}")
    if prog is None:
        raise ValueError("RAPID: no MODULE")
    return prog


# --------------------------------------------------------------------------------------------
# KUKA KRL

def krl_program(plan, name, *, io_base: int = IO_BASE) -> str:
    """KUKA KRL program (.src) of one robot: PTP with axis values in degrees, WAIT FOR $IN[n],
    $OUT[n] = TRUE.  KRL's PTP has no time argument: the planned time of each move is a comment
    (``; T=... s``); tune $VEL_AXIS / override to meet it."""
    r = _robot(plan, name)
    nums = signal_numbers(plan, io_base)
    prog = identifier(name, "R")
    steps = program_steps(plan, name)
    lines = ["&ACCESS RVP", "&REL 1", f"DEF {prog}( )",
             f"; robocell {plan.get('robocell_version', '')} program of robot {name} "
             f"({r.get('model', '')}), station {_station_label(plan)}",
             "; axis values in degrees; planned time of each move in its comment (T=... s)",
             "; interlocks: $OUT[n] = TRUE after a segment, WAIT FOR $IN[n] before one; the PLC",
             "; copies $OUT[n] of the setting robot to $IN[n] of the waiting one (interlocks.csv)"]
    own = sorted({e["signal"] for e in r.get("sync", [])}, key=lambda s: nums[s])
    for s in own:
        lines.append(f"; SIGNAL {identifier(s)} = {nums[s]}")
    lines.append("  BAS(#INITMOV, 0)")
    outputs = sorted({e["signal"] for e in r.get("sync", []) if e["kind"] == "signal"},
                     key=lambda s: nums[s])
    lines += [f"  $OUT[{nums[s]}] = FALSE" for s in outputs]
    home = r.get("home") or r["segments"][0]["q_start"]
    lines.append("  PTP " + _axes(home) + " ; home")
    lines.append("  ; cycle start")
    for st in steps:
        if st[0] == "move":
            lines.append(f"  PTP {_axes(st[1])} ; T={st[2]:.6f} s (segment {st[3]})")
        elif st[0] == "process":
            lines.append(f"  WAIT SEC {st[2]:.6f} ; PROCESS {st[1]}")
        elif st[0] == "set":
            lines.append("  WAIT SEC 0 ; stop the advance run: set the signal after the motion ended")
            lines.append(f"  $OUT[{nums[st[1]]}] = TRUE")
        else:
            lines.append(f"  WAIT FOR $IN[{nums[st[1]]}]")
    lines += ["END", ""]
    return "\n".join(lines)


def _axes(q):
    return "{" + ", ".join(f"A{k + 1} {x * DEG:.6f}" for k, x in enumerate(q)) + "}"


_RE_PTP = re.compile(r"^PTP \{([^}]*)\}\s*;\s*(home|T=([0-9.eE+-]+) s.*)$")


def parse_krl(text: str) -> ProgramText:
    """Read back a program written by :func:`krl_program` (signals by name via its header)."""
    prog = None
    by_num = {}
    started = False
    for raw in text.splitlines():
        line = raw.strip()
        if not line or line.startswith("&"):
            continue
        m = re.match(r"^DEF (\w+)\( \)$", line)
        if m:
            prog = ProgramText(m.group(1))
            continue
        if prog is None:
            raise ValueError(f"KRL: expected DEF, got {line!r}")
        m = re.match(r"^; SIGNAL (\w+) = (\d+)$", line)
        if m:
            prog.signals[m.group(1)] = int(m.group(2))
            by_num[int(m.group(2))] = m.group(1)
            continue
        if line.startswith(";") or line == "BAS(#INITMOV, 0)" or line == "END":
            continue
        m = _RE_PTP.match(line)
        if m:
            axes = [a.strip().split() for a in m.group(1).split(",")]
            if [a[0] for a in axes] != [f"A{k + 1}" for k in range(len(axes))]:
                raise ValueError(f"KRL: bad axis list {line!r}")
            q = tuple(float(a[1]) / DEG for a in axes)
            if m.group(2) == "home":
                prog.home = q
                started = True
            else:
                prog.steps.append(("move", q, float(m.group(3))))
            continue
        m = re.match(r"^WAIT SEC ([0-9.eE+-]+) ; PROCESS (.*)$", line)
        if m:
            prog.steps.append(("process", m.group(2), float(m.group(1))))
            continue
        if line.startswith("WAIT SEC 0 ;"):
            continue
        m = re.match(r"^\$OUT\[(\d+)\] = (TRUE|FALSE)$", line)
        if m:
            if m.group(2) == "TRUE":
                prog.steps.append(("set", by_num[int(m.group(1))]))
            elif started:
                raise ValueError(f"KRL: signal reset inside the cycle: {line!r}")
            continue
        m = re.match(r"^WAIT FOR \$IN\[(\d+)\]$", line)
        if m:
            prog.steps.append(("wait", by_num[int(m.group(1))]))
            continue
        raise ValueError(f"KRL: unexpected line {line!r}")
    if prog is None:
        raise ValueError("KRL: no DEF")
    return prog


# --------------------------------------------------------------------------------------------
# PLC interlock table

INTERLOCK_COLUMNS = ["signal", "set_by", "set_after_segment", "set_after", "waited_by",
                     "wait_before_segment", "wait_before", "zones", "io", "rapid_output",
                     "rapid_input", "krl_output", "krl_input"]


def _describe(plan, robot, k):
    seg = _robot(plan, robot)["segments"][k]
    if seg["kind"] == "process":
        return f"process {seg.get('task')} (segment {k})"
    return f"motion (segment {k})"


def interlock_table(plan, *, io_base: int = IO_BASE) -> str:
    """CSV, one row per signal: who sets it after which instruction, who waits for it before
    which instruction, the zones it protects and the I/O names on both sides."""
    nums = signal_numbers(plan, io_base)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(INTERLOCK_COLUMNS)
    for p in plan.get("sync_points", []):
        s, n = p["signal"], nums[p["signal"]]
        w.writerow([s, p["set_by"], p["after_segment"], _describe(plan, p["set_by"], p["after_segment"]),
                    p["waited_by"], p["before_segment"],
                    _describe(plan, p["waited_by"], p["before_segment"]),
                    ";".join(str(z) for z in p.get("zones", [])), n, f"do_{identifier(s)}",
                    f"di_{identifier(s)}", f"$OUT[{n}]", f"$IN[{n}]"])
    return buf.getvalue()


def parse_interlocks(text: str) -> list[dict]:
    """Read back an interlock table: sync points in the plan.json layout (+ ``io``)."""
    rows = list(csv.DictReader(io.StringIO(text)))
    out = []
    for row in rows:
        if set(row) != set(INTERLOCK_COLUMNS):
            raise ValueError(f"interlocks.csv: columns {sorted(row)} != {INTERLOCK_COLUMNS}")
        out.append({"signal": row["signal"], "set_by": row["set_by"],
                    "after_segment": int(row["set_after_segment"]), "waited_by": row["waited_by"],
                    "before_segment": int(row["wait_before_segment"]),
                    "zones": [int(z) for z in row["zones"].split(";") if z != ""],
                    "io": int(row["io"])})
    return out


# --------------------------------------------------------------------------------------------

def export_programs(plan, out_dir, *, io_base: int = IO_BASE, tool: str = "tool0") -> dict:
    """Write DIR/programs/<robot>.mod, <robot>.src and DIR/programs/interlocks.csv.

    Returns ``{"R1.mod": path, ..., "interlocks.csv": path}``.  Each file is written atomically."""
    folder = Path(out_dir) / "programs"
    written = {}
    names = [r["name"] for r in plan["robots"]]
    files = {identifier(n, "R") for n in names}
    if len(files) != len(names):
        raise ValueError(f"robot names {names} do not give distinct program names")
    for n in names:
        base = identifier(n, "R")
        written[f"{base}.mod"] = atomic_write_text(folder / f"{base}.mod",
                                                   rapid_module(plan, n, tool=tool))
        written[f"{base}.src"] = atomic_write_text(folder / f"{base}.src",
                                                   krl_program(plan, n, io_base=io_base))
    written["interlocks.csv"] = atomic_write_text(folder / "interlocks.csv",
                                                  interlock_table(plan, io_base=io_base))
    return written


def check_programs(plan, out_dir, *, io_base: int = IO_BASE) -> list[str]:
    """Parse DIR/programs/* back and compare with the plan: every robot's RAPID and KRL program
    is the plan's sequence of moves, processes, sets and waits, and interlocks.csv lists the plan's
    sync points.  Returns a list of differences (empty = the programs match the plan)."""
    folder = Path(out_dir) / "programs"
    out = []

    def same(parsed, want, label):
        if [s[0] for s in parsed] != [s[0] for s in want]:
            out.append(f"{label}: instruction sequence differs from the plan")
            return
        for k, (got, exp) in enumerate(zip(parsed, want)):
            if got[0] == "move":
                if not np.allclose(got[1], exp[1], atol=1e-6) or abs(got[2] - exp[2]) > 1e-5:
                    out.append(f"{label}: move {k} differs from the plan")
            elif got[0] == "process":
                if abs(got[2] - exp[2]) > 1e-5:
                    out.append(f"{label}: process {k} time differs from the plan")
            elif got[1] != identifier(exp[1]):
                out.append(f"{label}: step {k} signal {got[1]} != {exp[1]}")

    for r in plan["robots"]:
        want = program_steps(plan, r["name"])
        base = identifier(r["name"], "R")
        for ext, parse in ((".mod", parse_rapid), (".src", parse_krl)):
            path = folder / f"{base}{ext}"
            if not path.exists():
                out.append(f"{path}: missing")
                continue
            try:
                same(parse(path.read_text()).steps, want, str(path))
            except (ValueError, KeyError) as exc:
                out.append(f"{path}: {exc}")
    path = folder / "interlocks.csv"
    if not path.exists():
        out.append(f"{path}: missing")
    else:
        rows = parse_interlocks(path.read_text())
        nums = signal_numbers(plan, io_base)
        got = [{k: v for k, v in row.items() if k != "io"} for row in rows]
        if got != plan.get("sync_points", []):
            out.append(f"{path}: rows differ from the plan's sync_points")
        if any(nums.get(row["signal"]) != row["io"] for row in rows):
            out.append(f"{path}: I/O numbers differ from the plan's signal numbering")
    return out
