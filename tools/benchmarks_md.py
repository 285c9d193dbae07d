#!/usr/bin/env python3
"""Assemble docs/benchmarks.md from the snippets each benchmark writes (docs/_bench_*.md)."""
from pathlib import Path

DOCS = Path(__file__).resolve().parent.parent / "docs"
ORDER = ["_bench_lockstep.md", "_bench_modes.md", "_bench_world.md", "_bench_swarm.md", "_bench_packed.md", "_bench_neighbours.md", "_bench_cft.md", "_bench_core.md", "_bench_aco_maps.md", "_bench_bag.md",
         "_bench_assembly.md", "_bench_transport.md", "_bench_discovery.md", "_bench_netfault.md", "_bench_convert.md",
         "_bench_auth.md", "_bench_faults.md", "_bench_soak.md", "_bench_relay.md", "_bench_test_timings.md"]

HEAD = """# Benchmarks

Every figure here was measured by a script in `bench/` on the machine named in its section; `make bench`
re-runs them all and rewrites this page (`tools/benchmarks_md.py`). Medians unless said otherwise;
ratios come from the same run, side by side. Each section says how loaded the machine was: on a 2-core
machine shared with other jobs, real-time factors are lower bounds.
"""


# the heading of a snippet its benchmark writes without one
TITLES = {"_bench_lockstep.md": "## Lockstep: the same run whatever the load, the packing or the pace (bench/bench_lockstep.py)\n\n"
                                "Each run compared with the first of its mode: result.json but for wall-clock fields and "
                                "paths, series.csv, and the /world/ground_truth and /swarm/pose messages of the bag byte "
                                "for byte. The world's wall time per period is split into waiting for the robots' answers "
                                "(their computing and the DDS round trip: the barrier) and its own stepping and publishing.",
          "_bench_modes.md": "## Lockstep and free-running on the same seeds (bench/bench_modes.py)"}


def main() -> None:
    parts = [HEAD]
    for name in ORDER:
        f = DOCS / name
        if f.is_file():
            text = f.read_text().strip()
            if not text.startswith("#") and name in TITLES:
                text = TITLES[name] + "\n\n" + text
            parts.append(text + "\n")
        else:
            parts.append(f"(`{name}` has not been produced yet: run its benchmark.)\n")
    (DOCS / "benchmarks.md").write_text("\n".join(parts))
    print(f"wrote {DOCS / 'benchmarks.md'}")


if __name__ == "__main__":
    main()
