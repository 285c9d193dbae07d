"""The world process: the world node spun in a thread while its main thread runs the physics, until the run
ends, a signal or a lockstep fault (exit 3); then its last lines (the sim time it stopped at, lockstep's wall
times per period, what the swarm key refused) and a quiet shutdown. nodes/world.py's main runs it."""
from __future__ import annotations

import sys
import threading

import rclpy
import rclpy.executors
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

from collabots_ros.node_params import ParameterError
from collabots_ros.nodes.shutdown import quiet_stop, ros_init, stopping
from collabots_ros.nodes.world_lockstep import LockstepError


def _spin_quietly(executor) -> None:
    try:
        executor.spin()
    except (ExternalShutdownException, KeyboardInterrupt, rclpy.executors.ShutdownException):
        pass
    except Exception:
        if rclpy.ok():
            raise


def run(args: list[str] | None, node_cls) -> int:
    """The process's life: node_cls is WorldNode (nodes/world.py)."""
    if (err := ros_init("world", args=args)) is not None:
        print(err, file=sys.stderr)
        return 2
    node = None
    executor = SingleThreadedExecutor()
    spinner = None
    with quiet_stop(lambda: _close(node, executor, spinner)):
        try:
            node = node_cls()
            executor.add_node(node)
            spinner = threading.Thread(target=_spin_quietly, args=(executor,), daemon=True)
            spinner.start()
            node.run()
        except ParameterError as e:
            print(f"world: {e}", file=sys.stderr)
            return 2
        except LockstepError as e:
            print(f"world: lockstep: {e}", file=sys.stderr, flush=True)
            return 3
    return 0


def _close(node, executor, spinner) -> None:
    """Shut down without a traceback whatever signal arrives meanwhile (a second SIGINT, a SIGTERM)."""
    stopping()
    try:
        if node is not None:
            node.world.close()
            print(f"world: stopped at sim time {node.world.sim_time:.1f} s", file=sys.stderr, flush=True)
            if getattr(node, "period_walls", None):
                waits = sorted(x for x, _ in node.period_walls)
                rest = sorted(y for _, y in node.period_walls)
                print(f"world: lockstep {len(waits)} periods, wall ms per period: waiting for answers median "
                      f"{1e3 * waits[len(waits) // 2]:.2f}, stepping and publishing median {1e3 * rest[len(rest) // 2]:.2f}",
                      file=sys.stderr, flush=True)
            if getattr(node, "rejected_cmds", 0):
                print(f"world: {node.rejected_cmds} drive commands rejected (not finite, malformed or not lining up)",
                      file=sys.stderr, flush=True)
            if getattr(node, "refused_by_key", None):
                print("world: step commands and link requests refused by the swarm key: "
                      + ", ".join(f"{r} {n}" for r, n in sorted(node.refused_by_key.items())), file=sys.stderr, flush=True)
        executor.shutdown(timeout_sec=1.0)
        if spinner is not None:
            spinner.join(timeout=2.0)  # a spinner still inside rcl at exit aborts the process ("terminate called")
        if node is not None:
            node.destroy_node()
    except Exception:  # noqa: BLE001, S110 - the context may already be gone at shutdown
        pass
    rclpy.try_shutdown()
