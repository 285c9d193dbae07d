"""A node process's quiet stop: whatever signal arrives when, it ends without a traceback.

    def main(args=None) -> int:
        return quiet_main(_run, args)     # _run spins, and in its `finally` calls stopping() before clean-up
"""
from __future__ import annotations

import signal
from typing import Callable


def ros_init(prog: str, **kwargs) -> str | None:
    """rclpy.init(**kwargs); the reason in one line when rcl refuses the arguments (a params file that is not
    YAML, a malformed --ros-args), else None."""
    import rclpy
    try:
        rclpy.init(**kwargs)
    except Exception as e:  # noqa: BLE001 - rclpy's RCLError and friends: the user's arguments
        text = str(e).split(", at /")[0]  # rcl appends its source locations
        return f"{prog}: invalid ROS arguments: {text}"
    return None


def quiet_main(run: Callable[[list[str] | None], int], args: list[str] | None) -> int:
    """run(args), where a KeyboardInterrupt that lands between the spin's end and the clean-up is a stop."""
    try:
        return run(args)
    except KeyboardInterrupt:
        return 0


def stopping() -> None:
    """Already stopping: a further SIGINT or SIGTERM must not cut the summary or the clean-up short."""
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.SIG_IGN)
