"""robocell.report: the self-contained HTML report of a plan and the plots behind it.

    from robocell.report import write_report, plot_gantt, plot_station
    path = write_report(plan, "out")            # out/report.html, opens offline
    fig = plot_gantt(plan)                      # a matplotlib Figure (notebook: display(fig))

`plan` is a dict with the plan.json layout (docs/contracts.md); robocell.report.fixture makes an
example plan without running the optimizer.
"""
from robocell.report.html import read_plan, render_report, write_report
from robocell.report.plots import (plot_gantt, plot_gcd_3d, plot_pair_diagram, plot_robustness,
                                   plot_station, robot_colors)

__all__ = ["write_report", "render_report", "read_plan", "plot_gantt", "plot_pair_diagram",
           "plot_gcd_3d", "plot_station", "plot_robustness", "robot_colors"]
