"""`collabots experiment KIND`: the kinds are this package's modules (ordering.py, ...)."""
from __future__ import annotations

from collabots_ros.cli import dispatch

HELP = "experiments over several seeds: ordering, trails, size (`collabots experiment --help`)"


def main(argv: list[str]) -> int:
    return dispatch("collabots experiment", __name__, argv)
