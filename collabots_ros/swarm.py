"""The swarm launcher: the world and N robot processes, as `ros2 run` would start them, plus the
experiment's measurement. There is no controller in here: it starts, watches, measures and stops
(collabots_ros/launcher/; this module is its command: `swarm`, `python -m collabots_ros.swarm`).

    swarm --scenario default --robots 12 --duration 150
    swarm --demo                     # the README's main job

A swarm split over hosts (one domain; see docs/deployment.md):

    swarm --world-only  --network --domain-id 7 --discovery-server start=10.0.0.1:11811
    swarm --robots-only --network --domain-id 7 --discovery-server 10.0.0.1:11811 --ids 0-9
"""
from __future__ import annotations

import os
import sys

from collabots_ros.launcher.command_line import parse_args
from collabots_ros.launcher.config import UsageError
from collabots_ros.launcher.run import Swarm
from collabots_ros.viz.report import text_report


def prepare(argv: list[str] | None = None) -> Swarm | int:
    """The arguments and every input file checked, nothing started: the Swarm to run, or 2 after one line on
    stderr (or argparse's 0 for --help)."""
    from collabots_ros.param_spec import ParameterError
    from collabots_ros.sim.scenario import ScenarioError
    try:
        return Swarm(parse_args(argv))
    except SystemExit as e:  # argparse: --help (0), a bad argument (2, its usage and message printed)
        return e.code if isinstance(e.code, int) else 2
    except (UsageError, ScenarioError, ParameterError, FileNotFoundError) as e:
        say_error(f"swarm: {e}")
        return 2
    except UnicodeDecodeError as e:
        say_error(f"swarm: a scenario or params file is not UTF-8 text ({e.reason} at byte {e.start})")
        return 2
    except OSError as e:  # --out not writable, a file that cannot be read
        say_error(f"swarm: {e.filename or ''}: {e.strerror}" if e.strerror else f"swarm: {e}")
        return 2


def say_error(text: str) -> None:
    from collabots_ros.arguments import one_line
    print(one_line(text), file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    swarm = prepare(argv)
    if isinstance(swarm, int):
        return swarm
    res = swarm.run()
    print(text_report(res, swarm.samples), flush=True)
    if res.died or res.wedged or res.controller_errors:  # a robot stopped by its plug-in's failure: not a clean run
        return 1
    if swarm.loop.stop_reason.startswith("interrupted"):
        return 130
    return 0


def run_main() -> int:
    """Console-script entry: ends the process hard after the report (see the teardown note in launcher/run.py)."""
    code = main()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


if __name__ == "__main__":
    run_main()
