"""`collabots bag info FILE [--recover]`, like `ros2 bag info`."""
from __future__ import annotations

HELP = "duration, start/end, counts per topic and type, size, compression"


def main(argv: list[str]) -> int:
    from collabots_ros.bag.info import main as info_main
    return info_main(argv)
