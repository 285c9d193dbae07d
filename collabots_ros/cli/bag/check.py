"""`collabots bag check FILE ...`: verify every record of a bag (exit 0 intact, 1 damaged, 2 unusable)."""
from __future__ import annotations

HELP = "verify chunk CRCs, message indexes, the summary and the schemas (exit 1: damaged)"


def main(argv: list[str]) -> int:
    from collabots_ros.bag.check import main as check_main
    return check_main(argv)
