#!/usr/bin/env python3
"""docs/benchmarks.md, assembled from the snippets the benchmarks write (docs/_bench_*.md); every section ends
with the command that writes it and the commit it came from.

    python tools/benchmarks_md.py          assemble the page from the snippets as they are
    python tools/benchmarks_md.py --run    first run every benchmark of `make bench` in order (from the
                                           repository root, on an idle machine), stamping each snippet with its
                                           command and commit, then assemble the page

SECTIONS is the one list of what writes which snippet: `make bench` runs it, the page cites it.
"""
from __future__ import annotations

import argparse
import re
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
STAMP = "Made by `"  # the first words of the line --run appends to a snippet after each of its commands

# (snippet, the commands that write it, in order; why it is not in `make bench`, or "" when it is)
SECTIONS: list[tuple[str, list[str], str]] = [
    ("_bench_lockstep.md", ["-m bench.bench_lockstep --write docs/_bench_lockstep.md"], ""),
    ("_bench_modes.md", ["-m bench.bench_modes --write docs/_bench_modes.md"], ""),
    ("_bench_plugins.md", ["-m bench.bench_plugins --write docs/_bench_plugins.md"], ""),
    ("_bench_world.md", ["-m bench.bench_world"], ""),
    ("_bench_swarm.md", ["-m bench.bench_swarm"], ""),
    ("_bench_scale.md", ["-m bench.bench_scale"], ""),
    ("_bench_publish.md", ["-m bench.bench_publish"], ""),
    ("_bench_screen.md", ["-m bench.bench_screen"], ""),
    ("_bench_node_start.md", ["-m bench.bench_node_start"], ""),
    ("_bench_packed.md", ["-m bench.bench_packed --before /tmp/before --specs 20x1 20x5 20x20 40x4 40x20 200x20"],
     "it needs a checkout of the baseline commit in --before"),
    ("_bench_neighbours.md", ["-m bench.bench_neighbours"], ""),
    ("_bench_cft.md", ["-m bench.cft_stress --write docs/_bench_cft.md"], ""),
    ("_bench_core.md", ["-m bench.bench_core"], ""),
    ("_bench_aco_maps.md", ["-m bench.bench_aco_maps"], ""),
    ("_bench_bag.md", ["-m bench.bench_bag"], ""),
    ("_bench_bag_libs.md", ["-m bench.bench_bag_libs --write docs/_bench_bag_libs.md"], ""),
    ("_bench_assembly.md", [
        "-m bench.bench_assembly",
        "-m bench.bench_assembly --slope --append",
        "-m bench.bench_assembly --scenario slope_group --layer5 on --counts 8 10 12 --seeds 5 --until 250 --jobs 2 --append",
        "-m bench.bench_assembly --scenario slope --layer5 on --counts 14 --seeds 5 --until 300 --jobs 2 --append",
        "-m bench.bench_assembly --processes --counts 4 6 8 --seeds 5 --append",
        "-m bench.bench_assembly --processes --seeds 10 --scenario gap_narrow --append",
        "-m bench.bench_assembly --processes --scenario slope_group --counts 8 10 12 --seeds 5 --until 250 --append",
        "-m bench.bench_assembly --processes --scenario slope --counts 14 --seeds 5 --until 300 --real-time-factor 1.0 --append",
    ], ""),
    ("_bench_transport.md", ["-m bench.bench_transport"], ""),
    ("_bench_discovery.md", ["-m bench.bench_discovery"], ""),
    ("_bench_netfault.md", ["-m bench.bench_netfault"], "it needs root for its network namespaces (sudo)"),
    ("_bench_hosts.md", ["-m bench.bench_hosts --robots 200,1000"], "it needs root for its network namespaces (sudo)"),
    ("_bench_convert.md", ["-m bench.bench_convert"], ""),
    ("_bench_auth.md", ["-m bench.bench_auth"], ""),
    ("_bench_faults.md", ["-m bench.bench_faults"], "a sweep of hours over real processes, resumed from "
                                                    "bench/data/faults_runs.jsonl over several invocations"),
    ("_bench_soak.md", ["-m bench.bench_soak"], ""),
    ("_bench_relay.md", ["-m bench.bench_relay"], ""),
    ("_bench_test_timings.md", ["test/timings.py --doc docs/_bench_test_timings.md"], ""),
]

HEAD = """# Benchmarks

Every figure here was measured by a script in `bench/` (run from the repository root as
`python -m bench.<script>`; the runtime tests' own speed figures by `test/timings.py`, beside the tests'
helpers) on the machine named in its section. `make bench` re-runs every benchmark not marked "by hand" and
rewrites this page (`tools/benchmarks_md.py --run`); no table here is edited by hand. Each section ends with
the command that writes it and the commits its text names: the commit a run measured (stamped by `make
bench`, or written by the benchmark), or, for runs that did not record it, the commit that wrote the table
to the repository (the code measured is that one or an earlier one). Medians unless said otherwise; ratios
come from the same run, side by side. Each section says how loaded the machine was: on a 2-core machine
shared with other jobs, real-time factors are lower bounds.
"""

# the heading of a snippet its benchmark writes without one
TITLES = {"_bench_lockstep.md": "## Lockstep: the same run whatever the load, the packing or the pace (bench/bench_lockstep.py)\n\n"
                                "Each run compared with the first of its mode: result.json but for wall-clock fields and "
                                "paths, series.csv, and the /world/ground_truth and /swarm/pose messages of the bag byte "
                                "for byte. The world's wall time per period is split into waiting for the robots' answers "
                                "(their computing and the DDS round trip: the barrier) and its own stepping and publishing.",
          "_bench_modes.md": "## Lockstep and free-running on the same seeds (bench/bench_modes.py)",
          "_bench_plugins.md": "## The controller plug-ins over real processes, seed by seed (bench/bench_plugins.py)"}


def command_line(cmd: str) -> str:
    return f".venv/bin/python {cmd}"


def head_commit() -> str:
    """The commit the benchmarks are about to measure, as bench/common.py names it."""
    r = subprocess.run([sys.executable, "-c", "from bench.common import commit; print(commit())"], cwd=ROOT,
                       capture_output=True, text=True, check=False)
    return r.stdout.strip() or "unknown"


def run_all() -> None:
    """Every benchmark of `make bench`, in order; after each command its snippet gets a stamp line."""
    for name, commands, by_hand in SECTIONS:
        if by_hand:
            print(f"benchmarks_md: {name} is run by hand ({by_hand})", flush=True)
            continue
        for cmd in commands:
            code = head_commit()
            print(f"benchmarks_md: {command_line(cmd)}", flush=True)
            subprocess.run([sys.executable, *cmd.split()], cwd=ROOT, check=True)
            with (DOCS / name).open("a") as f:
                f.write(f"\n{STAMP}{command_line(cmd)}` at commit {code}, {time.strftime('%Y-%m-%d', time.gmtime())}.\n")


COMMIT = re.compile(r"\b[Cc]ommit ([0-9a-f]{7,}\+?)")


def source_line(commands: list[str], by_hand: str, text: str) -> str:
    """What wrote a snippet (its commands; in `make bench` or by hand, and why) and the commits it names."""
    cmds = "; ".join(f"`{command_line(c)}`" for c in commands)
    how = f"by hand, not in `make bench`: {by_hand}" if by_hand else "in `make bench`"
    commits = sorted(set(COMMIT.findall(text)))
    which = (f"commit {', '.join(commits)} (named above)" if commits else
             "each row's *code* column names its commit" if "*code*: the commit a row measured" in text else
             "no commit named: re-run it")
    return f"*Source: {cmds} ({how}); {which}.*"


def assemble() -> str:
    parts = [HEAD]
    for name, commands, by_hand in SECTIONS:
        f = DOCS / name
        if f.is_file():
            text = f.read_text().strip()
            if not text.startswith("#") and name in TITLES:
                text = TITLES[name] + "\n\n" + text
            parts.append(text + "\n\n" + source_line(commands, by_hand, text) + "\n")
        else:
            parts.append(f"(`{name}` has not been produced yet: `{command_line(commands[0])}`.)\n")
    return "\n".join(parts)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run", action="store_true", help="run every benchmark of `make bench` first")
    a = ap.parse_args(argv)
    if a.run:
        run_all()
    (DOCS / "benchmarks.md").write_text(assemble())
    print(f"wrote {DOCS / 'benchmarks.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
