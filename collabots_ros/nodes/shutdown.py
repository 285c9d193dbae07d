"""A node process's quiet stop: whatever signal arrives when, it ends without a traceback.

    def main(args=None) -> int:
        return quiet_main(_run, args)     # _run spins, and in its `finally` calls stopping() before clean-up
"""
from __future__ import annotations

import os
import signal
import sys
from typing import Callable


def ros_init(prog: str, **kwargs) -> str | None:
    """rclpy.init(**kwargs); the reason in one line when rcl refuses the arguments (a params file that is not
    YAML, a malformed --ros-args), else None."""
    import tempfile

    import rclpy
    # rcl logs its own "[ERROR] ... Failed to parse global arguments" on fd 2 before it raises: held back here,
    # and passed on unless the one line below says it
    with tempfile.TemporaryFile() as held:
        sys.stderr.flush()
        saved = os.dup(2)
        os.dup2(held.fileno(), 2)
        try:
            rclpy.init(**kwargs)
        except Exception as e:  # noqa: BLE001 - rclpy's RCLError and friends: the user's arguments
            text = str(e).split(", at /")[0].replace("\n", " ")  # rcl appends its source locations
            return f"{prog}: invalid ROS arguments: {text}"
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        held.seek(0)
        if said := held.read():
            sys.stderr.write(said.decode(errors="replace"))
            sys.stderr.flush()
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
