"""Two separate OS processes exchange every collabots_msgs type (and the Link service) over Fast DDS."""
import sys
from pathlib import Path

PEER = str(Path(__file__).resolve().parent / "peers" / "exchange_peer.py")


def test_two_processes_exchange_every_type(ros_env, procs, tmp_path):
    procs.start("pub", [sys.executable, PEER, "pub", "60"], env=ros_env)
    sub = procs.start("sub", [sys.executable, PEER, "sub", "40"], env=ros_env)
    rc = sub.proc.wait(timeout=60)
    out = sub.log_tail(40)
    assert rc == 0, out
    for name in ("RobotState", "PheromoneDeposit", "Chirp", "RobotStatus", "WorldStatus", "Link_Response"):
        assert f"received {name}" in out
    assert ros_env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SYSTEM_DEFAULT" and "FASTDDS_DEFAULT_PROFILES_FILE" in ros_env


def test_other_domain_hears_nothing(ros_env, procs):
    """Isolation is real: a subscriber in another domain receives none of it."""
    from collabots_ros.processes import DomainLease, isolated_env
    procs.start("pub", [sys.executable, PEER, "pub", "30"], env=ros_env)
    with DomainLease() as other:
        env = isolated_env(other.domain_id, ros_env)
        sub = procs.start("sub", [sys.executable, PEER, "sub", "6"], env=env)
        rc = sub.proc.wait(timeout=30)
    assert rc == 1 and "FAILED" in sub.log_tail()
