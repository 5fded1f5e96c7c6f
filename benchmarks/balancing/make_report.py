"""Concatenate benchmarks/balancing/out/{summary,rcmax,mtsp,routing}.md into
benchmarks/results/balancing.md (summary.md is written by hand from the tables)."""
from common import OUT, REPO

parts = [(OUT / f"{n}.md") for n in ("summary", "rcmax_lagr_v3_compare", "rcmax", "rcmax_long",
                                     "rcmax_long_v3", "mtsp", "routing")]
text = ("# Balancing benchmarks\n\nScripts: `benchmarks/balancing/{rcmax,mtsp,routing}_bench.py` "
        "(options `--data-dir` (default ../shared/data or $ROBOCELL_DATA), `--time-limit`, `--seed`), "
        "then `make_report.py`; `rcmax_compare.py BEFORE AFTER` (before/after table of the dedicated "
        "method) and `rcmax_verify.py --name OUT` (re-check of solutions saved with "
        "`rcmax_bench.py --save-solutions`, own instance parser). Machine: 2 cores, shared with up to 7 other developers while the "
        "benchmarks ran (load average 7-11), so every time below is inflated and noisy; the three "
        "benchmark scripts also ran at the same time as each other.\n\n")
text += "\n".join(p.read_text() for p in parts if p.exists())
(REPO / "benchmarks" / "results" / "balancing.md").write_text(text)
print("written")
