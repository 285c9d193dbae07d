"""What the test suite costs, test by test, from a run with COLLABOTS_TEST_CPU=FILE (test/conftest.py).

    COLLABOTS_TEST_CPU=/tmp/cost.jsonl make test
    .venv/bin/python tools/test_cost.py /tmp/cost.jsonl [--top 25] [--hints test/durations.txt]

It prints the suite's CPU seconds (each test's worker and every child it waited for: robot processes, the
world, the launcher) and wall seconds, the share of the top tests, and the tests by CPU. CPU seconds do not
depend on the machine's load the way wall seconds do, so they say what a test costs even when other work
runs beside it. With --hints it writes the wall seconds the suite orders its tests by (longest first).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

HEADER = ("# wall seconds per test from a whole-suite run (tools/test_cost.py --hints writes it): the suite starts\n"
          "# the longest first so that no long test is left to run alone at the end. Order only; outcomes never\n"
          "# depend on it.\n")


def load(path: Path) -> dict[str, dict[str, float]]:
    rows: dict[str, dict[str, float]] = {}
    for line in path.read_text(encoding="utf-8").splitlines():
        if line.strip():
            r = json.loads(line)
            rows[r["test"]] = {"cpu": float(r["cpu"]), "wall": float(r["wall"])}
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("cost", type=Path, help="the JSON lines COLLABOTS_TEST_CPU wrote")
    ap.add_argument("--top", type=int, default=25)
    ap.add_argument("--hints", type=Path, help="write the ordering hints (tests of at least --min-wall s)")
    ap.add_argument("--min-wall", type=float, default=1.5)
    a = ap.parse_args(argv)
    try:
        rows = load(a.cost)
    except (OSError, ValueError, KeyError) as e:
        print(f"test_cost: cannot read {a.cost}: {e}", file=sys.stderr)
        return 2
    cpu = sum(r["cpu"] for r in rows.values())
    wall = sum(r["wall"] for r in rows.values())
    by_cpu = sorted(rows.items(), key=lambda kv: -kv[1]["cpu"])
    top = sum(r["cpu"] for _, r in by_cpu[:a.top])
    print(f"{len(rows)} tests: {cpu:.0f} CPU s, {wall:.0f} wall s summed over tests; "
          f"the top {a.top} by CPU hold {top:.0f} CPU s ({100 * top / max(cpu, 1e-9):.0f}%)")
    print(f"{'CPU s':>7} {'wall s':>7}  test")
    for name, r in by_cpu[:a.top]:
        print(f"{r['cpu']:7.1f} {r['wall']:7.1f}  {name}")
    if a.hints:
        lines = [f"{r['wall']:.0f} {name}" for name, r in sorted(rows.items(), key=lambda kv: -kv[1]["wall"])
                 if r["wall"] >= a.min_wall]
        a.hints.write_text(HEADER + "\n".join(lines) + "\n", encoding="utf-8")
        print(f"wrote {len(lines)} hints to {a.hints}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
