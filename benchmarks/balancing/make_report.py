"""Concatenate benchmarks/balancing/out/{summary,rcmax,mtsp,routing}.md into
benchmarks/results/balancing.md (summary.md is written by hand from the tables)."""
from common import OUT, REPO

parts = [(OUT / f"{n}.md") for n in ("summary", "rcmax60_merged", "prof_new60_compare",
                                     "rcmax_lagr_v3_compare", "rcmax", "rcmax_long",
                                     "rcmax_long_v3", "mtsp", "routing")]
text = ("# Balancing benchmarks\n\nScripts: `benchmarks/balancing/{rcmax,mtsp,routing}_bench.py` "
        "(options `--data-dir` (default ../shared/data or $ROBOCELL_DATA), `--time-limit`, `--seed`), "
        "then `make_report.py`; `rcmax_compare.py BEFORE AFTER` (before/after table of the dedicated "
        "method) and `rcmax_verify.py --name OUT` (re-check of solutions saved with "
        "`rcmax_bench.py --save-solutions`, own instance parser), `rcmax_merge.py` (60 s table: "
        "dedicated method on all instances + HiGHS/CP-SAT runs on subsets). Machine: 2 cores, shared "
        "with other developers while the benchmarks ran (up to 7 for the earlier runs, load average "
        "7-11; 3 for the final 60 s run, load average 4.4-7.2), so every time below is inflated and "
        "noisy; benchmark scripts also ran at the same time as each other.\n\n")
text += "\n".join(p.read_text() for p in parts if p.exists())
(REPO / "benchmarks" / "results" / "balancing.md").write_text(text)
print("written")
