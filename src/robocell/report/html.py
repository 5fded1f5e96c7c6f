"""The self-contained HTML report of a plan: `write_report(plan, out_dir, station=None)`.

One file, `out_dir/report.html`, with every plot inline as SVG and the styles inline: it opens
offline and makes no request. Sections: summary, Gantt chart, coordination diagrams (pairwise and
3D for three robots), the station from above and from the side, robustness, the programs with
their interlocks, the PLC interlock table.
"""
from __future__ import annotations

import datetime as _dt
import html
import io
import re
from pathlib import Path


from robocell.report import plots
from robocell.result import above_bound

PROGRAM_SUFFIXES = (".mod", ".modx", ".prg", ".src", ".dat", ".ls", ".jbi", ".script", ".txt", ".csv")
MAX_PROGRAM_CHARS = 60_000


def _svg(fig) -> str:
    """A figure as inline <svg> markup (no XML header, no external reference)."""
    import matplotlib
    buf = io.StringIO()
    with matplotlib.rc_context({"svg.hashsalt": "robocell", "svg.fonttype": "path"}):
        fig.savefig(buf, format="svg", metadata={"Date": None})
    text = buf.getvalue()
    text = text[text.index("<svg"):]
    text = re.sub(r"<metadata>.*?</metadata>", "", text, count=1, flags=re.S)
    return re.sub(r'<svg ([^>]*)width="[^"]*" height="[^"]*"',
                  lambda m: f'<svg {m.group(1)}style="max-width:100%;height:auto" ', text, count=1)


def resolve_station(plan: dict, station=None):
    """(station or None, note): the given station, the example station, or load_station(plan["station"])."""
    if station is not None:
        return station, ""
    name = str(plan.get("station") or "")
    from robocell.report.fixture import example_station_from_name
    example = example_station_from_name(name)
    if example is not None:
        return example, ""
    try:
        from robocell.station import load_station
    except ImportError:
        return None, "robocell.station.load_station is not available"
    try:
        return load_station(name), ""
    except Exception as exc:   # a station file moved or invalid: the report still shows the rest
        return None, f"station {name!r} could not be loaded: {exc}"


def _coordination_figure(plan, a, b):
    """The pair's diagram drawn from the plan. (robocell.coordination.plot.plot_coordination_diagram
    draws from a CoordinationProblem and schedule; the report needs the plan's executed times, the
    checked cells and the synchronization points, so it uses robocell.report.plots.plot_pair_diagram.)"""
    return plots.plot_pair_diagram(plan, a, b), "robocell.report.plots.plot_pair_diagram"


def _fmt(x, unit=" s", digits=2):
    if x is None:
        return "–"
    if isinstance(x, (int, float)):
        return f"{x:.{digits}f}{unit}"
    return html.escape(str(x))


def _table(header: list[str], rows: list[list], cls: str = "") -> str:
    th = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{c}</td>" for c in row) + "</tr>" for row in rows)
    return f'<table class="{cls}"><thead><tr>{th}</tr></thead><tbody>{body}</tbody></table>'


def summary_rows(plan: dict) -> list[tuple[str, str]]:
    ct, lb = plan.get("cycle_time"), plan.get("lower_bound")
    base = (plan.get("baseline") or {})
    rows = [("Cycle time (executed, sync delays included)", _fmt(ct)),
            ("Makespan of the coordination schedule (no sync delays)", _fmt(plan.get("schedule_makespan"))),
            ("Lower bound on the optimal cycle time", _fmt(lb))]
    if ct and above_bound(ct, lb) is not None:
        rows.append(("Above the lower bound: (cycle − bound) / bound",
                     f"{100 * above_bound(ct, lb):.1f} %"))
    names = {"routing_rcmax": "R‖Cmax on cheapest arcs", "routing_lp": "LP over the routes",
             "routing_lp_rcmax": "R‖Cmax on the LP's route bounds",
             "routing_exact": "exact routing optimum"}
    parts = [f"{label} {_fmt(v)}" for k, label in names.items()
             if (v := (plan.get("bounds") or {}).get(k)) is not None]
    if parts:
        rows.append(("Lower bounds computed (the best is reported)", html.escape("; ".join(parts))))
    if base.get("cycle_time"):
        b = base["cycle_time"]
        rows.append((f"Baseline ({html.escape(base.get('method', ''))})", _fmt(b)))
        if ct:
            rows.append(("Improvement over the baseline", f"{100 * (b - ct) / b:.1f} %"))
    counts = plan.get("counts") or {}
    rows.append(("Tasks / zones / synchronization points",
                 f"{counts.get('tasks', sum(len(r.get('tasks', [])) for r in plan['robots']))} / "
                 f"{counts.get('zones', len(plan.get('zones', [])))} / "
                 f"{counts.get('sync_points', len(plan.get('sync_points', [])))}"))
    rows.append(("Robots", html.escape(", ".join(f"{r['name']} ({r.get('model', '?')})" for r in plan["robots"]))))
    rows.append(("Status of the coordination model", html.escape(str(plan.get("status", "–")))))
    if "limits_hit" in plan:
        rows.append((f"Reproducible with seed {plan.get('seed', '?')}",
                     html.escape(reproducibility(plan))))
    return rows


def reproducibility(plan: dict) -> str:
    """'yes ...' or 'no: ...' with the reason: which time cap cut which search."""
    hits = [str(h) for h in plan.get("limits_hit") or []]
    if not hits:
        return "yes: every search stopped on its work budget, not on the clock"
    return ("no: the clock, not a work budget, ended " + "; ".join(hits)
            + ", so a rerun with the same seed on a slower or busier machine may give another plan"
            + " (a longer --time-limit lets these searches finish on their budgets)")


def is_hold(segment: dict) -> bool:
    """A motion segment that does not move (the short hold at home that starts and ends a
    program, where a robot can wait for a signal): listed as a hold, not as a move."""
    if segment.get("kind") != "motion" or segment.get("waypoints"):
        return False
    a, b = segment.get("q_start"), segment.get("q_end")
    return a is not None and b is not None and len(a) == len(b) and all(
        abs(float(x) - float(y)) <= 1e-9 for x, y in zip(a, b))


def _segment_label(robot: dict, k: int) -> str:
    s = robot["segments"][k]
    if s["kind"] == "process":
        return f"process {s.get('task') or ''}".strip()
    prev = next((robot["segments"][i].get("task") for i in range(k - 1, -1, -1)
                 if robot["segments"][i]["kind"] == "process"), None)
    if is_hold(s):
        return f"hold at {prev or 'home'}"
    nxt = next((robot["segments"][i].get("task") for i in range(k + 1, len(robot["segments"]))
                if robot["segments"][i]["kind"] == "process"), None)
    return f"move {prev or 'home'} → {nxt or 'home'}"


def program_listing(plan: dict, robot: dict) -> str:
    """A robot-neutral listing of one robot's program with its interlocks, one line per instruction."""
    sps = {sp["signal"]: sp for sp in plan.get("sync_points", [])}
    waits = {w["before_segment"]: w for w in robot.get("waits", [])}
    lines = [f"! program of {robot['name']} ({robot.get('model', '?')}): {len(robot['segments'])} segments, "
             f"{len(robot.get('tasks', []))} tasks"]

    def why(sig):
        sp = sps.get(sig)
        if not sp:
            return ""
        zones = [f"Z{z + 1}" for z in sp.get("zones", [])]
        zs = ", ".join(zones) if len(zones) <= 6 else ", ".join(zones[:5]) + f", ... ({len(zones)} zones)"
        return f"zone {zs}: {sp['set_by']} before {sp['waited_by']}"
    for k, s in enumerate(robot["segments"]):
        for e in robot.get("sync", []):
            if e["kind"] == "wait" and e["segment"] == k:
                w = waits.get(k)
                planned = f", planned wait {w['duration']:.2f} s" if w else ""
                lines.append(f"       WAIT_SIGNAL {e['signal']:<8} ! {why(e['signal'])}{planned}")
        if k in waits and not any(e["kind"] == "wait" and e["segment"] == k for e in robot.get("sync", [])):
            lines.append(f"       ! planned wait {waits[k]['duration']:.2f} s (no signal)")
        op = "PROCESS" if s["kind"] == "process" else "HOLD   " if is_hold(s) else "MOVE_J "
        dur = f"{s['duration'] * 1000:.0f} ms" if s["duration"] < 0.005 else f"{s['duration']:.2f} s"
        lines.append(f"{k:4d}  {op} {_segment_label(robot, k):<28} ! t = {s['start']:7.2f} s, {dur}")
        for e in robot.get("sync", []):
            if e["kind"] == "signal" and e["segment"] == k:
                lines.append(f"       SET_SIGNAL  {e['signal']:<8} ! {why(e['signal'])}")
    return "\n".join(lines)


def plc_rows(plan: dict) -> list[list[str]]:
    io_names = _io_names(plan)
    rows = []
    for sp in plan.get("sync_points", []):
        a = next((r for r in plan["robots"] if r["name"] == sp["set_by"]), None)
        b = next((r for r in plan["robots"] if r["name"] == sp["waited_by"]), None)
        after = _segment_label(a, sp["after_segment"]) if a else ""
        before = _segment_label(b, sp["before_segment"]) if b else ""
        rows.append([f"<b>{html.escape(sp['signal'])}</b>", html.escape(sp["set_by"]),
                     f"after segment {sp['after_segment']} ({html.escape(after)})",
                     html.escape(sp["waited_by"]), f"before segment {sp['before_segment']} ({html.escape(before)})",
                     ", ".join(f"Z{z + 1}" for z in sp.get("zones", [])),
                     html.escape(io_names.get(sp["signal"], "–"))])
    return rows


def _exported_programs(out_dir: Path) -> list[tuple[str, str]]:
    """Program and interlock files that an exporter wrote next to plan.json."""
    found = []
    for p in sorted(out_dir.rglob("*")):
        if p.is_file() and p.suffix.lower() in PROGRAM_SUFFIXES and p.name != "report.html":
            try:
                text = p.read_text(errors="replace")
            except OSError:
                continue
            if len(text) > MAX_PROGRAM_CHARS:
                text = text[:MAX_PROGRAM_CHARS] + "\n... (truncated)"
            found.append((str(p.relative_to(out_dir)), text))
    return found[:40]


def _generated_programs(plan: dict) -> list[tuple[str, str]]:
    """RAPID and KRL programs and the interlock CSV made in memory by robocell.export, when the
    directory has none (e.g. a plan written by hand or by another tool)."""
    try:
        from robocell.export.programs import identifier, interlock_table, krl_program, rapid_module
    except ImportError:
        return []
    out = []
    try:
        for r in plan["robots"]:
            base = identifier(r["name"], "R")
            out.append((f"programs/{base}.mod", rapid_module(plan, r["name"])))
            out.append((f"programs/{base}.src", krl_program(plan, r["name"])))
        out.append(("programs/interlocks.csv", interlock_table(plan)))
    except Exception as exc:   # an exporter that cannot handle this plan must not sink the report
        return [("programs (not generated)", f"robocell.export failed on this plan: {exc}")]
    return out


def _io_names(plan: dict) -> dict[str, str]:
    """signal -> 'I/O n: do_x / di_x, $OUT[n] / $IN[n]' from robocell.export, if available."""
    try:
        from robocell.export.programs import identifier, signal_numbers
        nums = signal_numbers(plan)
    except Exception:
        return {}
    return {s: f"{n}: do_{identifier(s)} / di_{identifier(s)}; $OUT[{n}] / $IN[{n}]" for s, n in nums.items()}


CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Helvetica,Arial,sans-serif;margin:0;color:#222;background:#fafafa}
header{background:#23395d;color:#fff;padding:14px 28px}
header h1{margin:0;font-size:22px} header p{margin:4px 0 0;opacity:.85;font-size:13px}
nav{background:#e8edf5;padding:6px 28px;font-size:13px;position:sticky;top:0;z-index:2}
nav a{margin-right:14px;color:#23395d;text-decoration:none}
main{padding:8px 28px 40px;max-width:1400px}
section{background:#fff;border:1px solid #e2e2e2;border-radius:6px;padding:12px 18px;margin:14px 0}
h2{font-size:18px;margin:4px 0 8px;color:#23395d}
p.help{font-size:13px;color:#444;max-width:980px;line-height:1.45}
table{border-collapse:collapse;font-size:13px;margin:6px 0}
td,th{border:1px solid #ddd;padding:3px 8px;text-align:left;vertical-align:top}
th{background:#f0f3f8}
pre{background:#f6f8fa;border:1px solid #e1e4e8;padding:8px;font-size:12px;overflow:auto;max-height:460px}
.figure{margin:8px 0}
.grid{display:flex;flex-wrap:wrap;gap:12px}
.grid .figure{flex:1 1 520px;max-width:700px}
.note{font-size:12px;color:#8a5a00}
.banner{margin:14px 0;padding:10px 16px;border-radius:6px;font-size:14px}
.banner.fail{background:#fde8e8;border:2px solid #c0392b;color:#7b1d14}
.banner.ok{background:#e9f6ec;border:1px solid #6fbf73;color:#1e5b24;font-size:13px}
details summary{cursor:pointer;font-weight:600;margin:4px 0}
"""


def verification_banner(violations: list[str] | None, full: bool) -> str:
    """The banner at the top of the report: red when the plan fails verification."""
    if violations is None:
        return ""
    if violations:
        items = "".join(f"<li>{html.escape(v)}</li>" for v in violations[:12])
        more = f"<li>... and {len(violations) - 12} more</li>" if len(violations) > 12 else ""
        return ('<div class="banner fail" id="verify-failed"><b>This plan FAILS verification</b> '
                f"({len(violations)} violation(s)); its figures cannot be trusted. Run "
                "<code>robocell verify STATION plan.json</code> for the details.<ul>"
                f"{items}{more}</ul></div>")
    what = ("clearance, tasks, precedences, limits, interlocks and the headline figures"
            if full else "the headline figures (cycle time, makespan, bound, counts) recomputed "
            "from the programs; run <code>robocell verify</code> for the full check")
    return f'<div class="banner ok" id="verify-ok">Verified: {what}.</div>'


def check_plan_figures(plan: dict, station=None, *, full: bool = False) -> tuple[list[str], bool]:
    """(violations, full): the full independent verify when `full` and the station is known
    and usable, else the headline figures only (cheap, no station); `full` says which ran."""
    from robocell.errors import RobocellError
    from robocell.pipeline.verify import check_headlines, verify
    if full and station is not None:
        try:
            return list(verify(station, plan).violations), True
        except RobocellError:      # e.g. a schematic station without kinematic models
            pass
    try:
        return check_headlines(plan), False
    except (KeyError, TypeError, ValueError, IndexError) as exc:
        return [f"the plan's figures cannot be recomputed ({type(exc).__name__}: {exc})"], False


def render_report(plan: dict, station=None, out_dir: Path | None = None, *,
                  violations: list[str] | None = None, full_verify: bool = False) -> str:
    """The report as an HTML string (see write_report). `violations`: the verification result
    shown in the banner (None: no banner)."""
    from robocell.export.plan import station_label
    station, station_note = resolve_station(plan, station)
    title = station.name if station is not None and getattr(station, "name", None) else station_label(plan)
    names = [r["name"] for r in plan["robots"]]
    parts = []
    notes = []

    def section(sid, title, body):
        parts.append(f'<section id="{sid}"><h2>{html.escape(title)}</h2>{body}</section>')

    # summary
    rows = [[f"{k}", v] for k, v in summary_rows(plan)]
    stages = plan.get("stages") or []
    def value(v):
        if v is None:
            return "–"
        if isinstance(v, bool):
            return "yes" if v else "no"
        if isinstance(v, float):
            return f"{v:.4g}"
        if isinstance(v, dict):
            return "(" + ", ".join(f"{str(k).replace('_', ' ')} {value(x)}" for k, x in v.items()) + ")"
        if isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            if all("candidate" in x for x in v):
                # the coordination candidates: name and cycle time, or why they failed
                return "; ".join(f"{x.get('candidate', '?')} "
                                 + (f"{x['cycle_time']:.2f} s" if "cycle_time" in x else "failed: "
                                    + str(x.get("error", ""))[:60]) for x in v)
            return "; ".join(value(x) for x in v)
        if isinstance(v, (list, tuple)):
            return ", ".join(value(x) for x in v) or "none"
        return str(v)

    def details(s):
        extra = {k: v for k, v in s.items() if k not in ("name", "seconds", "status")}
        text = ", ".join(f"{k.replace('_', ' ')} {value(v)}" for k, v in extra.items())
        return html.escape(text if len(text) <= 400 else text[:397] + "...")
    st = _table(["stage", "seconds", "status", "details"],
                [[html.escape(s["name"]), f"{s.get('seconds') or 0:.2f}", html.escape(str(s.get("status", ""))),
                  details(s)] for s in stages], "stages") if stages else "<p>No stage timings in the plan.</p>"
    section("summary", "Summary",
            '<p class="help">The <b>cycle time</b> is the time from the start of the cycle until the last '
            "robot is back home. The <b>lower bound</b> is a proven value no plan can beat, so the gap says "
            "how much could at most still be gained. The <b>baseline</b> is a simple plan made without "
            "optimization, for comparison.</p>"
            + _table(["", "value"], rows, "summary") + "<h3>Runtime per stage</h3>" + st)

    # gantt
    section("gantt", "Gantt chart",
            '<p class="help">One row per robot, time from the cycle start to the right. Light bars are '
            "motions, solid bars are processes (welds, with the task name), red hatched bars are planned "
            "waits, black bars are synchronization delays (the robot stops and asks the PLC for a signal). "
            "The thin coloured lines under a row are the <b>zones</b> the robot holds: from entering the "
            "first to leaving the last segment in which it could collide with another robot. Arrows go "
            "from the robot that sets a signal to the robot that waits for it.</p>"
            f'<div class="figure" id="fig-gantt">{_svg(plots.plot_gantt(plan))}</div>')

    # coordination diagrams
    pairs = []
    for i in range(len(names)):
        for j in range(i + 1, len(names)):
            a, b = names[i], names[j]
            has_cells = any({p["a"], p["b"]} == {a, b} for p in (plan.get("coordination") or {}).get("pairs", []))
            has_zone = any({z["a"], z["b"]} == {a, b} for z in plan.get("zones", []))
            if has_cells or has_zone:
                pairs.append((a, b))
    figs = []
    for a, b in pairs:
        fig, _ = _coordination_figure(plan, a, b)
        figs.append(f'<div class="figure coordination" data-pair="{a}-{b}">{_svg(fig)}</div>')
    coord = (plan.get("coordination") or {})
    stats = ""
    if coord:
        stats = (f"<p>Segment pairs: {coord.get('num_segment_pairs', '–')}, collision-checked: "
                 f"{coord.get('num_checked', '–')}, lazy iterations: {coord.get('iterations', '–')}.</p>")
    body = ('<p class="help">A coordination diagram shows two robots at once. The x axis is the first '
            "robot's program, the y axis the second's, each laid out by the nominal duration of its "
            "segments (waits excluded); the grid lines are the via-points where a robot may stop. A point "
            "(x, y) means: robot 1 is at x in its program while robot 2 is at y. Red cells are segment pairs "
            "in which the two robots would collide if executed at the same time, green cells were checked "
            "and are free, white cells were not checked (they are far from every schedule tried). A "
            "<b>zone</b> (outlined) groups colliding cells; one robot must leave it before the other enters. "
            "The black line is the executed schedule: diagonal when both move, horizontal when the y robot "
            "waits, vertical when the x robot waits; it never crosses red. Diamonds are the synchronization "
            "points: the waiting robot may pass its via-point only after the other robot has passed its "
            "own.</p>" + stats)
    body += '<div class="grid">' + "".join(figs) + "</div>" if figs else "<p>No zones: the robots never share space.</p>"
    if len(names) >= 3:
        trio = _busiest_trio(plan, names)
        body += ("<h3>Generalized coordination diagram for three robots</h3>"
                 '<p class="help">With three robots the diagram becomes a box with one axis per robot. A zone '
                 "between two robots does not depend on the third, so it is a prism through the whole box; "
                 "the schedule is a 3D path from the near corner (all robots at the start) to the far corner "
                 "that passes around every prism.</p>"
                 f'<div class="figure" id="fig-gcd3d">{_svg(plots.plot_gcd_3d(plan, trio))}</div>')
    section("coordination", "Coordination diagrams", body)

    # station
    if station is not None:
        fig = plots.plot_station(plan, station)
        section("station", "Station",
                '<p class="help">The cell from above and from the side: the part (blue) on its fixtures, each '
                "robot at its home configuration, and its tasks as dots in the robot's colour, numbered in "
                "the order the robot performs them; the line is the robot's sequence from home through its "
                f"tasks back home.</p><div class=\"figure\" id=\"fig-station\">{_svg(fig)}</div>")
    else:
        section("station", "Station", f'<p class="note">Station views not drawn: {html.escape(station_note)}.</p>')

    # robustness
    if plan.get("robustness"):
        rob = plan["robustness"]
        section("robustness", "Robustness",
                '<p class="help">Real motion times vary. Each run varies every motion time at random by up '
                f"to ±{100 * rob.get('perturbation', 0):.0f} % and executes the programs with the interlocking "
                "policies: <b>fixed order</b> keeps the optimized order of the zones, <b>FIFO</b> gives a zone "
                "to whichever robot asks first (common industrial practice), on the optimizer's zones and, "
                "as a cell programmer would set them up, on one interlock zone per block of colliding "
                "cells. The histograms show the resulting cycle times; a run that deadlocks has none.</p>"
                f'<div class="figure" id="fig-robustness">{_svg(plots.plot_robustness(plan))}</div>')
    else:
        section("robustness", "Robustness", "<p>No robustness study in this plan.</p>")

    # programs and PLC table
    prog = ('<p class="help">Each robot runs its program from top to bottom. <code>WAIT_SIGNAL</code> '
            "stops the robot until the PLC reports that the named signal is set; <code>SET_SIGNAL</code> "
            "tells the PLC that the robot has left the zone. Times are from the plan.</p>")
    for r in plan["robots"]:
        prog += (f'<details open><summary>{html.escape(r["name"])}</summary>'
                 f'<pre class="program">{html.escape(program_listing(plan, r))}</pre></details>')
    exported = _exported_programs(out_dir) if out_dir is not None else []
    if not exported:
        exported = _generated_programs(plan)
    if exported:
        prog += ("<h3>Robot programs (ABB RAPID, KUKA KRL) and the interlock table</h3>"
                 '<p class="help">The same programs in the robots\' languages, as written by '
                 "robocell.export (click to open).</p>")
        for name, text in exported:
            prog += (f'<details class="exported"><summary>{html.escape(name)}</summary>'
                     f"<pre>{html.escape(text)}</pre></details>")
    section("programs", "Programs with interlocks", prog)
    plc = plc_rows(plan)
    section("plc", "PLC interlock table",
            '<p class="help">One row per synchronization signal: who sets it and when, who waits for it and '
            "where, and the zones it protects.</p>"
            + (_table(["signal", "set by", "when", "waited by", "where", "zones",
                       "I/O (RAPID out / in; KRL out / in)"], plc, "plc")
               if plc else "<p>No synchronization points.</p>")
            + "<h3>Zones</h3>"
            + ("<p>No zones: the robots never need to wait for each other.</p>" if not plan.get("zones") else "")
            + _table(["zone", "robot A", "A segments", "robot B", "B segments", "first"],
                     [[f"Z{i + 1}", z["a"], f"{z['a_segments'][0]}–{z['a_segments'][1]}", z["b"],
                       f"{z['b_segments'][0]}–{z['b_segments'][1]}", z.get("first") or "–"]
                      for i, z in enumerate(plan.get("zones", []))], "zones") * bool(plan.get("zones")))

    nav = "".join(f'<a href="#{i}">{t}</a>' for i, t in [
        ("summary", "Summary"), ("gantt", "Gantt"), ("coordination", "Coordination"), ("station", "Station"),
        ("robustness", "Robustness"), ("programs", "Programs"), ("plc", "PLC table")])
    ct = plan.get("cycle_time")
    stamp = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    foot = "".join(f"<li>{html.escape(n)}</li>" for n in notes + ([station_note] if station_note else []))
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<meta http-equiv="Content-Security-Policy" content="default-src 'none'; style-src 'unsafe-inline'; img-src data:">
<title>robocell report: {html.escape(str(title))}</title><style>{CSS}</style></head>
<body><header><h1>robocell report — {html.escape(str(title))}{' — FAILS VERIFICATION' if violations else ''}</h1>
<p>cycle time {_fmt(ct)} · {len(names)} robots · robocell {html.escape(str(plan.get('robocell_version', '')))} · {stamp}</p></header>
<nav>{nav}</nav><main>{verification_banner(violations, full_verify)}{''.join(parts)}
<section id="notes"><h2>Notes</h2><ul>{foot or '<li>none</li>'}</ul></section></main></body></html>
"""


def _busiest_trio(plan, names):
    """The three robots sharing the most zones (the first three on a tie)."""
    from itertools import combinations
    best, score = names[:3], -1
    for trio in combinations(names, 3):
        n = sum(1 for z in plan.get("zones", []) if z["a"] in trio and z["b"] in trio)
        if n > score:
            best, score = list(trio), n
    return best


def write_report(plan: dict, out_dir, station=None, *, verify: bool = False) -> Path:
    """Write `out_dir/report.html` (atomically) and return its path.

    `plan`: a dict with the plan.json layout. `station`: the Station the plan was made for; by default
    it is loaded from plan["station"] (the station views are left out, with a note, if that fails).
    The headline figures are always recomputed from the programs; `verify=True` runs the full
    independent verify (robocell.pipeline.verify) when the station is known. A plan that fails
    gets a red banner at the top."""
    from robocell.export.plan import atomic_write_text
    out_dir = Path(out_dir)
    st, _ = resolve_station(plan, station) if verify else (station, "")
    violations, full = check_plan_figures(plan, st, full=verify)
    return atomic_write_text(out_dir / "report.html",
                             render_report(plan, station if st is None else st, out_dir,
                                           violations=violations, full_verify=full))


def read_plan(path) -> dict:
    """plan.json from a directory or a file path, validated against plan.schema.json, with a clear
    error when it is missing or invalid."""
    from robocell.errors import StationError
    from robocell.export.plan import read_plan as read_plan_file
    from robocell.export.plan import PlanError
    p = Path(path)
    if p.is_dir():
        p = p / "plan.json"
    if not p.exists():
        raise StationError("no plan.json here", file=str(p),
                           fix="run `robocell optimize STATION --out DIR` first, or `robocell report DIR --example`")
    if p.is_dir():
        raise StationError("is a folder, not a plan.json file", file=str(p), fix="give the plan file")
    fix = "write the plan again with `robocell optimize STATION --out DIR`"
    try:
        return read_plan_file(p)
    except PlanError as exc:     # unreadable input: exit 2, not the exit 1 of a violation
        text = str(exc).removeprefix(f"{p}: ")
        if len(text) > 300:
            text = text[:297] + "..."
        raise StationError(f"unreadable plan: {text}", file=str(p), fix=fix) from None
    except UnicodeDecodeError:
        raise StationError("unreadable plan: not UTF-8 text", file=str(p), fix=fix) from None
    except RecursionError:
        raise StationError("unreadable plan: nested too deeply", file=str(p), fix=fix) from None
    except OSError as exc:
        raise StationError(f"cannot read the plan ({exc.strerror})", file=str(p),
                           fix="check the path and its permissions") from None


def write_plan(plan: dict, out_dir) -> Path:
    """Write out_dir/plan.json atomically after validating it (used by `--example`)."""
    from robocell.export.plan import write_plan as write_plan_file
    return write_plan_file(plan, Path(out_dir) / "plan.json")
