"""`collabots bag recover DAMAGED OUT`: the complete chunks of a cut or damaged bag, as a new file."""
from __future__ import annotations

HELP = "the complete chunks of a cut or damaged bag, as a new file"


def main(argv: list[str]) -> int:
    from collabots_ros.bag.recover import main as recover_main
    return recover_main(argv)
