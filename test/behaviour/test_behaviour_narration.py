"""The robot's log lines on phase changes: one line per change, none while nothing changes."""
from collabots_ros.behaviour.assembly import Call, Phase, SelfAssembly
from collabots_ros.behaviour.chirp import TargetEstimate
from collabots_ros.behaviour.layers.shared import Memory
from collabots_ros.behaviour.narration import PhaseLog
from collabots_ros.behaviour.layers.perimeter import ProbePhase, TargetProbe


def test_probe_lines_on_each_phase_retry_and_target_change():
    log, m = PhaseLog(), Memory(robot_id=0, probe=TargetProbe(probe_timeout=40.0, probe_max_chord=3.0))
    assert log.probe(m, 1.0, 2.0, 0.1) is None  # idle, as at the start: nothing to say
    m.probe.phase = ProbePhase.CHORD
    assert log.probe(m, 1.0, 2.0, 3.0) == "probe chord at (1.00, 2.00) t 3.0, retries 0, target unknown"
    assert log.probe(m, 1.5, 2.0, 3.5) is None  # moving alone is no news
    m.probe.retries = 1
    assert log.probe(m, 1.5, 2.0, 4.0) == "probe chord at (1.50, 2.00) t 4.0, retries 1, target unknown"
    m.probe.phase, m.probe.estimate = ProbePhase.DONE, (3.0, 4.0, 0.5)
    m.target = TargetEstimate(x=3.0, y=4.0, radius=0.5, heard=9.0)
    assert log.probe(m, 3.2, 4.1, 9.0) == "probe done at (3.20, 4.10) t 9.0: disc centre (3.00, 4.00) r 0.50, 1 retries"
    m.target = None
    assert log.probe(m, 3.2, 4.1, 20.0).startswith("probe done at (3.20, 4.10) t 20.0")  # the target lost: news


def test_assembly_lines_name_the_call_and_links():
    log, a = PhaseLog(), SelfAssembly(3)
    assert log.assembly(a, 0.0, 0.0, 0.0) == "assembly idle at (0.00, 0.00) t 0.0, links []"
    assert log.assembly(a, 0.1, 0.0, 0.1) is None
    a.phase, a.call = Phase.GOTO, Call(origin=5, mx=2.0, my=1.0, heard=1.0)
    assert log.assembly(a, 0.5, 0.0, 1.2) == ("assembly goto at (0.50, 0.00) t 1.2, call of robot 5 meeting at "
                                              "(2.00, 1.00), links []")
    a.links, a.phase = {7, 4}, Phase.MEMBER
    assert log.assembly(a, 2.0, 1.0, 5.0).endswith("links [4, 7]")
