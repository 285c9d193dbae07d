"""The launcher's options (parsing and the plan only; the runs are in test/runtime): a swarm split over hosts,
the default packing, the listeners the world waits for."""
import pytest

from collabots_ros.launcher.command_line import parse_args
from collabots_ros.launcher.config import UsageError, parse_discovery_server, parse_ids


def test_ids_lists_and_ranges():
    assert parse_ids("0-3") == [0, 1, 2, 3]
    assert parse_ids("5,0,2-3") == [0, 2, 3, 5]
    for bad in ("", "a", "3-1", "-2", "1-b"):
        with pytest.raises(UsageError):
            parse_ids(bad)


def test_discovery_server_spec():
    assert parse_discovery_server(None) == (None, None)
    assert parse_discovery_server("start") == ("127.0.0.1:0", None)
    assert parse_discovery_server("start=10.1.2.3:11811") == ("10.1.2.3:11811", "10.1.2.3:11811")
    assert parse_discovery_server("10.1.2.3:11811") == (None, "10.1.2.3:11811")
    for bad in ("host:1", "10.1.2.3", "10.1.2.300:5", "start=1.2.3.4:0", "1.2.3.4:99999"):
        with pytest.raises(UsageError):
            parse_discovery_server(bad)


def test_a_part_of_a_swarm_needs_a_domain_and_ids_need_robots_only():
    with pytest.raises(UsageError, match="domain-id"):
        parse_args(["--world-only"])
    with pytest.raises(UsageError, match="robots-only"):
        parse_args(["--ids", "0-3"])
    with pytest.raises(UsageError, match="kill"):
        parse_args(["--world-only", "--domain-id", "5", "--kill", "1@3"])
    a = parse_args(["--robots-only", "--domain-id", "5", "--ids", "2-4", "--network"])
    assert a.ids == [2, 3, 4] and a.network and a.robots_only
    with pytest.raises(SystemExit):
        parse_args(["--world-only", "--robots-only", "--domain-id", "5"])


def test_default_nodes_per_process_is_one_robot_per_process_then_one_process_per_core():
    from collabots_ros.launcher.config import default_nodes_per_process
    assert [default_nodes_per_process(n, cores=2) for n in (1, 8, 12, 13, 20, 40, 80, 200)] == [1, 1, 1, 7, 10, 20, 40, 100]
    assert default_nodes_per_process(40, cores=8) == 1
    assert default_nodes_per_process(49, cores=8) == 7
    assert parse_args(["--nodes-per-process", "0"]).nodes_per_process == 0  # auto, resolved per run
    with pytest.raises(UsageError, match="nodes-per-process"):
        parse_args(["--nodes-per-process", "-1"])


def test_until_reached_counts_robots_and_is_off_by_default():
    assert parse_args([]).until_reached == 0
    assert parse_args(["--until-reached", "3"]).until_reached == 3
    with pytest.raises(UsageError, match="until-reached"):
        parse_args(["--until-reached", "-1"])


@pytest.mark.parametrize("exclude, want", [([], (2, 2)), (["/robot_*/sensors"], (2, 2)), (["/swarm/chirp"], (1, 2)),
                                           (["/swarm/*"], (1, 2)), (["/world/ground_truth"], (2, 1)),
                                           (["/robot_*", "/swarm/*", "/world/*"], (1, 1))])
def test_the_world_waits_for_the_listeners_the_recorder_and_markers_are(exclude, want, tmp_path):
    """The first period waits for each robot's swarm writers to match every listener that takes all swarm
    topics, and for the ground truth writer to match those that take it: a recorder that leaves some out must
    not be waited for there (it was: the run never started)."""
    from collabots_ros.launcher.command_line import parse_args
    from collabots_ros.launcher.plan import RunPlan
    argv = ["--robots", "4", "--out", str(tmp_path), "--record", str(tmp_path / "r.mcap")]
    plan = RunPlan(parse_args(argv + [x for p in exclude for x in ("--record-exclude", p)]))
    assert plan.listeners() == want
    world = plan.world_command()
    assert f"listeners:={want[0]}" in world and f"truth_listeners:={want[1]}" in world
    assert RunPlan(parse_args(argv[:4] + ["--no-markers"])).listeners() == (0, 0)

