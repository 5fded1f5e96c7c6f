"""robocell.report: the self-contained HTML report of a plan and the plots behind it.

    from robocell.report import write_report, plot_gantt, plot_station
    path = write_report(plan, "out")            # out/report.html, opens offline
    fig = plot_gantt(plan)                      # a matplotlib Figure (notebook: display(fig))

`plan` is a dict with the plan.json layout (docs/contracts.md); robocell.report.fixture makes an
example plan without running the optimizer.
"""
_LAZY = {name: "robocell.report.html" for name in ("read_plan", "render_report", "write_report")}
_LAZY.update({name: "robocell.report.plots" for name in (
    "plot_gantt", "plot_gcd_3d", "plot_pair_diagram", "plot_robustness", "plot_station",
    "robot_colors")})

__all__ = sorted(_LAZY)


def __getattr__(name):  # matplotlib is imported on first use, so that the CLI starts fast
    if name in _LAZY:
        import importlib
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'robocell.report' has no attribute {name!r}")
