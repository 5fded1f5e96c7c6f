"""Concatenate benchmarks/balancing/out/{summary,rcmax,mtsp,routing}.md into
benchmarks/results/balancing.md (summary.md is written by hand from the tables)."""
from common import OUT, REPO

parts = [(OUT / f"{n}.md") for n in ("summary", "rcmax", "rcmax_long", "mtsp", "routing")]
text = ("# Balancing benchmarks\n\nScripts: `benchmarks/balancing/{rcmax,mtsp,routing}_bench.py` "
        "(options `--data-dir` (default ../shared/data or $ROBOCELL_DATA), `--time-limit`, `--seed`), "
        "then `make_report.py`. Machine: 2 cores, shared with up to 7 other developers while the "
        "benchmarks ran (load average 7-11), so every time below is inflated and noisy; the three "
        "benchmark scripts also ran at the same time as each other.\n\n")
text += "\n".join(p.read_text() for p in parts if p.exists())
(REPO / "benchmarks" / "results" / "balancing.md").write_text(text)
print("written")
