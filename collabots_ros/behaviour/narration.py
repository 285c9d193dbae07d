"""The lines a robot logs when its finder's probe or its layer 5 changes phase: what a failed run is read from.

Pure: the robot node logs what these return (None: nothing changed since the last line).
"""
from __future__ import annotations

from collabots_ros.behaviour.layers.perimeter import ProbePhase
from collabots_ros.behaviour.layers.shared import Memory


class PhaseLog:
    def __init__(self) -> None:
        self._probe_key: tuple[int, int, bool] = (0, 0, False)  # the start: idle, no retry, no target
        self._assembly_phase = None

    def probe(self, memory: Memory, x: float, y: float, t: float) -> str | None:
        """The probe, phase by phase (and each retry, and the target becoming known or lost)."""
        pr = memory.probe
        key = (int(pr.phase), pr.retries, memory.target is not None)
        if key == self._probe_key:
            return None
        self._probe_key = key
        where = f"at ({x:.2f}, {y:.2f}) t {t:.1f}"
        if pr.phase == ProbePhase.DONE and pr.estimate is not None:
            cx, cy, r = pr.estimate
            return f"probe done {where}: disc centre ({cx:.2f}, {cy:.2f}) r {r:.2f}, {pr.retries} retries"
        return (f"probe {pr.phase.name.lower()} {where}, retries {pr.retries}, "
                f"target {'known' if memory.target is not None else 'unknown'}")

    def assembly(self, a, x: float, y: float, t: float) -> str | None:
        """Layer 5's phase changes (a: SelfAssembly), with the call it follows."""
        if a.phase == self._assembly_phase:
            return None
        self._assembly_phase = a.phase
        call = (f", call of robot {a.call.origin} meeting at ({a.call.mx:.2f}, {a.call.my:.2f})"
                if a.call is not None else "")
        return f"assembly {a.phase.value} at ({x:.2f}, {y:.2f}) t {t:.1f}{call}, links {sorted(a.links)}"
