"""A node process's quiet stop: whatever signal arrives when, it ends without a traceback.

    def main(args=None) -> int:
        return quiet_main(_run, args)     # _run spins inside `with quiet_stop(close)`; close calls stopping() first
"""
from __future__ import annotations

import os
import signal
import sys
from collections.abc import Iterator
from contextlib import contextmanager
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


@contextmanager
def quiet_stop(close: Callable[[], None]) -> Iterator[None]:
    """A node process's spin and run: a signal (KeyboardInterrupt, rclpy's ExternalShutdownException), or an
    exception once rclpy has shut down, is a stop; close() runs however the body ended."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    try:
        yield
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        if rclpy.ok():
            raise
        # a publish raced the signal handler's shutdown ("publisher's context is invalid"): a stop
    finally:
        close()
