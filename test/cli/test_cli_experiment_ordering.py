"""`collabots experiment ordering`: its options, and the report it builds from finished runs' series.csv."""
import json
from types import SimpleNamespace

import pytest

from collabots_ros.cli import main
from collabots_ros.cli.experiment.ordering import parse
from collabots_ros.metrics.experiment import write_series


def one_line(capsys, argv, *words):
    assert main(["experiment", "ordering", *argv]) == 2
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(err) == 1, err
    for w in words:
        assert w in err[0], err[0]


def test_options_reach_the_runs():
    _, a = parse(["--robots", "30", "--seeds", "2", "--first-seed", "4", "--nodes-per-process", "5",
                  "--duration", "90", "--until-formed"])
    assert (a.robots, a.seeds, a.first_seed, a.nodes_per_process, a.duration, a.until_formed) == (
        30, 2, 4, 5, 90.0, True)
    _, d = parse([])
    assert (d.scenario, d.robots, d.seeds, d.nodes_per_process, d.real_time_factor) == ("default", 20, 3, 1, 1.0)


@pytest.mark.parametrize("argv, words", [
    (["--nodes-per-process", "0"], ["--nodes-per-process must be >= 1"]),
    (["--robots", "-3"], ["--robots must be >= 0"]),
    (["--duration", "0"], ["--duration must be a number > 0"]),
    (["--duration", "nan"], ["--duration must be a number > 0"]),
    (["--real-time-factor", "-1"], ["--real-time-factor must be >= 0"]),
    (["--seeds", "0"], ["--seeds must be >= 1"]),
])
def test_bad_options_are_one_line_and_exit_2(capsys, argv, words):
    one_line(capsys, argv, *words)


def test_report_only_without_runs_is_one_line(capsys, tmp_path):
    one_line(capsys, ["--report-only", "--out", str(tmp_path)], "--report-only", "seed1/series.csv")


def test_report_only_pools_the_runs_under_out(capsys, tmp_path):
    # two finished 20-robot runs: a clock held at 0, a search at low Δ, robots joining the ring, the ring
    for seed, speed in ((1, 0.9), (2, 0.7)):
        held = [(0.0, 0.0, 0.0, 0.0)] * 5
        search = [(0.2 * (k + 1), 0.0, 0.2, speed) for k in range(10)]
        ring = [(3.0 + 0.2 * k, k / 20, 0.1, 0.3) for k in range(1, 21)]
        samples = [SimpleNamespace(t=t, delta=d, v_mag=v * 0.2, v_norm=v, speed=s * 0.2, speed_norm=s, n=20)
                   for t, d, v, s in held + search + ring]
        write_series(samples, tmp_path / f"seed{seed}" / "series.csv")
    assert main(["experiment", "ordering", "--report-only", "--seeds", "2", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    low = next(ln for ln in out.splitlines() if ln.strip().startswith("0.05 |")).split("|")
    # 10 search samples + Δ 1/20 per run, the held clock left out; speed (0.9 and 0.7 runs) pooled
    assert int(low[1]) == 22 and int(low[2]) == 2
    assert float(low[4]) == pytest.approx((10 * 0.9 + 0.3 + 10 * 0.7 + 0.3) / 22, abs=1e-3)
    summary = json.loads((tmp_path / "table1.json").read_text())
    assert [b["samples"] for b in summary["bins"]] == [22, 2, 2, 2, 4, 2, 2, 24]
    assert summary["error"]["speed_norm"]["bins"] == 8 and summary["seeds"] == [1, 2]
    assert (tmp_path / "ordering_experiment.png").stat().st_size > 0
    assert "| 0.05 | [0.000, 0.075) | 22 | 2 |" in (tmp_path / "table1.md").read_text()
