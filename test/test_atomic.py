"""Result files are written whole or not at all (collabots_ros/atomic.py): a writer that fails half way leaves
the old file and no temporary; a resumed experiment given a broken results.json says so in one line, exit 2."""
from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace

import pytest

from collabots_ros import atomic
from collabots_ros.cli import main as cli_main
from collabots_ros.metrics.experiment import write_series
from collabots_ros.viz.report import plot_series


def sample(t: float):
    return SimpleNamespace(t=t, delta=0.5, v_mag=0.1, v_norm=0.2, speed=0.1, speed_norm=0.3, n=4)


def only(d: Path) -> list[str]:
    return sorted(p.name for p in d.iterdir())


def test_a_failed_write_keeps_the_old_file_and_leaves_no_temporary(tmp_path):
    p = tmp_path / "result.json"
    atomic.write_text(p, "old")
    with pytest.raises(RuntimeError), atomic.atomic_open(p) as f:
        f.write("half of the new")
        raise RuntimeError("the writer died")
    assert p.read_text() == "old" and only(tmp_path) == ["result.json"]
    atomic.write_text(p, "new")
    assert p.read_text() == "new" and only(tmp_path) == ["result.json"]
    assert p.stat().st_mode & 0o777 == 0o666 & ~atomic._UMASK  # not mkstemp's 0600


def test_series_csv_is_written_whole_or_not_at_all(tmp_path):
    p = write_series([sample(0.0), sample(0.1)], tmp_path / "series.csv")
    good = p.read_text()
    assert good.count("\n") == 3
    broken = [sample(0.2), SimpleNamespace(t=0.3)]  # the second row cannot be written
    with pytest.raises(AttributeError):
        write_series(broken, p)
    assert p.read_text() == good and only(tmp_path) == ["series.csv"]


def test_pictures_are_written_whole_or_not_at_all(tmp_path):
    png = plot_series([sample(0.0), sample(1.0)], tmp_path / "ordering.png")
    data = png.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(ValueError):  # matplotlib knows no such format: fails before a byte is written
        plot_series([sample(0.0)], tmp_path / "ordering.nosuchformat")
    assert png.read_bytes() == data and only(tmp_path) == ["ordering.png"]


def test_a_bag_directory_gets_its_metadata_whole(tmp_path):
    from collabots_ros.bag.writer import BagWriter
    bag = tmp_path / "run"
    with BagWriter(bag) as w:
        w.add_topic("/clock", "rosgraph_msgs/msg/Clock")
        w.write("/clock", b"\x00\x01\x00\x00" + b"\x00" * 8, 1)
    assert "metadata.yaml" in only(bag) and not [n for n in only(bag) if n.endswith(".tmp") or ".tmp." in n]


@pytest.mark.parametrize("content,words", [
    (b'{"runs": [{"scenario": "wall", "condition": "on", "se', ["not a results file to resume"]),  # cut off
    (b"\x89PNG\r\n\x1a\n\xff\xfe garbage", ["not a results file to resume"]),
    (b"", ["not a results file to resume"]),
    (b'{"runs": 5}', ["'runs' is not a list"]),
    (b'{"meta": {}}', ["no 'runs'"]),
    (b'{"runs": [{"scenario": "wall"}]}', ["no 'condition'"]),
    (b'[1, 2]', ["not a results file to resume"]),
    (None, ["cannot read", "to resume"]),  # a directory where the file should be
])
def test_resuming_from_a_broken_results_json_is_one_line_and_exit_2(tmp_path, capsys, content, words):
    path = tmp_path / "results.json"
    if content is None:
        path.mkdir()
    else:
        path.write_bytes(content)
    assert cli_main(["experiment", "trails", "--out", str(tmp_path), "--seeds", "1"]) == 2
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(err) == 1 and str(path) in err[0] and "Traceback" not in err[0], err
    for w in words:
        assert w in err[0], err[0]
    if content is not None:
        assert path.read_bytes() == content  # left as it was, for its owner to look at


def test_report_only_reads_a_results_json_written_by_the_helper(tmp_path, capsys):
    runs = [{"scenario": "wall", "condition": "on", "seed": 1, "half": 10.0, "all": 20.0, "sim_time": 30.0,
             "wall_time": 31.0, "load_end": 0.5, "died": []}]
    atomic.write_text(tmp_path / "results.json", json.dumps({"runs": runs}))
    code = cli_main(["experiment", "trails", "--out", str(tmp_path), "--seeds", "1", "--plan", "wall:on",
                     "--report-only"])
    assert code == 0, capsys.readouterr().err
    assert (tmp_path / "trails.png").read_bytes()[:4] == b"\x89PNG"
