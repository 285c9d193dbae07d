"""A run's processes: started in order (discovery server, recorder, world, markers, robots, staggered), which
process runs which robots, a wedged one restarted, a robot killed, and every one stopped at the end."""
from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path

from collabots_ros import atomic
from collabots_ros.launcher.plan import RunPlan
from collabots_ros.processes import ProcessGroup, discovery_server_cmd, free_udp_port

STOP_WAIT, STOP_WAIT_PER_NODE = 4.0, 0.08  # wall s from SIGINT to SIGTERM: a process, and per node in it
RECORD_GRACE = 0.5  # wall s the recorder gets for the last messages in flight before their senders stop


class RunChildren:
    def __init__(self, plan: RunPlan, stopping: Callable[[], bool]):
        """stopping(): a signal came (start no more robots)."""
        self.plan, self.config, self.stopping = plan, plan.config, stopping
        self.procs = ProcessGroup(log_dir=plan.out / "logs")
        self.robot_children: dict[int, object] = {}
        self.robot_cmds: dict[str, tuple[list[str], dict[str, str]]] = {}  # child name -> (cmd, env): restarts
        self.world = None
        self.ds_child = None
        self.recorder = None

    def start_discovery_server(self) -> str | None:
        """Start this run's discovery server if asked; the address participants use (or None)."""
        a = self.config
        if a.ds_listen is None:
            return a.ds_address
        host, _, port = a.ds_listen.rpartition(":")
        port = int(port) or free_udp_port(host)
        self.ds_child = self.procs.start("discovery_server", discovery_server_cmd(host, port))
        time.sleep(0.5)  # let it bind before the first participant announces itself
        return f"{host}:{port}"

    def start(self, env: dict[str, str]) -> None:
        a = self.config
        if a.measure_only:
            return  # the others were started elsewhere (ros2 launch, launch/swarm.launch.py)
        if a.record:  # first, so that it is listening before the clock starts
            Path(a.record).parent.mkdir(parents=True, exist_ok=True)
            rec_env = dict(env, ROS_SUPER_CLIENT="TRUE") if env.get("ROS_DISCOVERY_SERVER") else env
            self.recorder = self.procs.start("record", self.plan.record_command(), env=rec_env)
        if not a.robots_only:
            self.start_world(env)
        self.start_robots(env)
        self.write_pids()

    def start_world(self, env: dict[str, str]) -> None:
        self.world = self.procs.start("world", self.plan.world_command(), env=env)
        if not self.config.no_markers:
            self.procs.start("markers", self.plan.markers_command(), env=env)

    def start_robots(self, env: dict[str, str]) -> None:
        for name, group, cmd in self.plan.robot_commands():
            if self.stopping():
                break  # Ctrl-C while starting: start no more
            child = self.procs.start(name, cmd, env=env)
            self.robot_cmds[name] = (cmd, env)
            for i in group:
                self.robot_children[i] = child
            time.sleep(self.config.stagger)

    def processes_of(self, ids) -> list:
        """The distinct robot processes running these robots (one each, however many of its robots are named)."""
        return list({id(self.robot_children[i]): self.robot_children[i] for i in ids if i in self.robot_children}.values())

    def group_of(self, child) -> list[int]:
        """The robots a process runs."""
        return sorted(i for i, c in self.robot_children.items() if c is child)

    def alive_robot_processes(self) -> int:
        return sum(c.alive() for c in {id(c): c for c in self.robot_children.values()}.values())

    def kill(self, rid: int, t_kill: float, say: Callable[[str], None]) -> None:
        child = self.robot_children[rid]
        say(f"swarm: killing robot {rid} ({child.name}) at sim {t_kill:.1f} s")
        self.procs.stop(child, sigint_wait=0.0, sigterm_wait=0.0)

    def restart(self, child, note: Callable[[object], str]):
        """A new process for a wedged one, its log kept: the new lines follow a marker line, note(the stopped
        child)."""
        self.procs.stop(child, sigint_wait=0.5, sigterm_wait=0.5)
        cmd, env = self.robot_cmds[child.name]
        fresh = self.procs.start(child.name, cmd, env=env, keep_log=note(child))
        for i in self.group_of(child):
            self.robot_children[i] = fresh
        self.write_pids()
        return fresh

    def write_pids(self) -> None:
        """out/pids.json: each child's name and pid (a restarted robot process: the new one)."""
        # in start order: a restarted process's entry is the new one's
        atomic.write_text(self.plan.out / "pids.json", json.dumps({c.name: c.pid for c in self.procs.children}))

    def stop_all(self) -> list:
        """Stop every process, the recorder last; those left running. A process of many nodes gets longer
        before SIGTERM: it may be in the middle of a period, and it prints one summary per node (at 125 nodes
        a process and 4 s, three processes of eight printed none)."""
        wait = STOP_WAIT + STOP_WAIT_PER_NODE * self.plan.nodes_per_process
        if self.recorder is not None:
            # the last period's messages are reliable but still on their way to the recorder: give them
            # time before their senders stop, then stop the recorder last (nothing recorded is lost)
            time.sleep(RECORD_GRACE)
            self.procs.stop_all_but(self.recorder, sigint_wait=wait)
        self.procs.stop_all(sigint_wait=wait)
        return self.procs.alive()
