"""Concatenate benchmarks/balancing/out/*.md into benchmarks/results/balancing.md."""
from common import OUT, REPO

parts = [(OUT / f"{n}.md") for n in ("rcmax", "mtsp", "routing")]
text = ("# Balancing benchmarks\n\nScripts: `benchmarks/balancing/{rcmax,mtsp,routing}_bench.py` "
        "(`--data-dir`, `--time-limit`, `--seed`), then `make_report.py`. Machine: 2 cores, shared.\n\n")
text += "\n".join(p.read_text() for p in parts if p.exists())
(REPO / "benchmarks" / "results" / "balancing.md").write_text(text)
print("written")
