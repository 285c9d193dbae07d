"""The benchmarks: one script a module, run from the repository root as `python -m bench.<script>`.

Each writes its table to a docs/_bench_*.md snippet; tools/benchmarks_md.py assembles docs/benchmarks.md
from them, and `make bench` runs them all (docs/benchmarks.md names each section's command and commit).
"""
