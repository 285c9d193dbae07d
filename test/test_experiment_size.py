"""`collabots experiment size` (collabots_ros/cli/experiment/size.py) end to end: real lockstep runs of two
small swarms, the table, the JSON and the PNG; --report-only gives the same table from the runs' files; a
bad count list or a count the scenario cannot hold is one line and exit 2, before any process starts."""
import json
import subprocess
import sys

from collabots_ros.metrics.size_report import per_robot_rates, size_rows


def size(*args, env=None, timeout=240):
    return subprocess.run([sys.executable, "-m", "collabots_ros.cli", "experiment", "size", *args],
                          capture_output=True, text=True, timeout=timeout, env=env)


def test_size_experiment_runs_each_count_and_reports(tmp_path, ros_env):
    out = tmp_path / "size"
    args = ["--scenario", "small", "--robots", "3,2", "--seeds", "1", "--first-seed", "2", "--duration", "6",
            "--out", str(out)]
    r = size(*args, env=ros_env)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-2000:]
    summary = json.loads((out / "swarm_size.json").read_text())
    assert [row["robots"] for row in summary["rows"]] == [2, 3] and summary["trouble"] == []
    for n in (2, 3):
        res = json.loads((out / f"n{n}_seed2" / "result.json").read_text())
        assert res["robots"] == n and res["seed"] == 2 and res["sim_time"] >= 5.7
        # RobotState at 5 Hz, counted by the world period by period: exactly 5 per robot per sim s here
        assert res["messages_sent"]["states"] == round(5 * n * res["sim_time"]), res["messages_sent"]
        assert abs(per_robot_rates(res)[0] - 5.0) < 0.2 + per_robot_rates(res)[1] + per_robot_rates(res)[2]
    table = (out / "swarm_size.md").read_text()
    assert table.count("\n") == 4 and "| 2 | 1 |" in table and "| 3 | 1 |" in table
    assert (out / "swarm_size.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    again = size(*args, "--report-only")
    assert again.returncode == 0 and (out / "swarm_size.md").read_text() == table
    assert size_rows({3: [json.loads((out / "n3_seed2" / "result.json").read_text())]}, 6.0)[0].runs == 1


def test_size_experiment_refuses_bad_counts_at_once(tmp_path):
    for args, said in ((["--robots", "10,x"], "--robots must be comma-separated whole numbers"),
                       (["--robots", "0"], "--robots must name counts >= 1"),
                       (["--scenario", "default", "--fixed-arena", "--robots", "10,300"], "cannot place 300 robots"),
                       (["--robots", "10,2000"], "2000")):
        r = size(*args, "--out", str(tmp_path / "o"), timeout=60)
        assert r.returncode == 2 and r.stderr.count("\n") == 1 and said in r.stderr, r.stderr
        assert not (tmp_path / "o").exists() or not any((tmp_path / "o").iterdir())
