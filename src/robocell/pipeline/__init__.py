"""robocell.pipeline: the station pipeline behind `robocell optimize` (docs/pipeline.md).

    optimize.py   optimize(station): the stages chained, the candidate loop with its feedback
    context.py    what the stages share: Context, routing graphs, motions, programs as segments
    balance.py    routing problem, lower bound, partitioning conflicts, feedback from waits
    sequence.py   lazy sequencing: motions planned, routes re-sequenced on what was learned
    coordinate.py segment-pair oracle, lazy coordination, robustness completion, route variants
    baseline.py   the baseline a cell would run without robocell
    planjson.py   plan.json assembly;   run.py  outputs written atomically
    verify.py     verify(station, plan): the independent check
"""
