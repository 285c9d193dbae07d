"""`collabots bag SUB-VERB`: the sub-verbs are this package's modules (info.py, recover.py, ...)."""
from __future__ import annotations

from collabots_ros.cli import dispatch

HELP = "MCAP bags: info, recover, ... (`collabots bag --help`)"


def main(argv: list[str]) -> int:
    return dispatch("collabots bag", __name__, argv)
