"""`collabots` verbs: found by module, the same argument conventions for every verb and sub-verb."""
import subprocess
import sys
import textwrap

import pytest

from collabots_ros.cli import dispatch, main, verbs


def one_line(capsys, code, argv, *words):
    assert main(argv) == code
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(err) == 1, err
    for w in words:
        assert w in err[0], err[0]


def test_help_lists_every_verb_with_its_line(capsys):
    assert main(["--help"]) == 0
    out = capsys.readouterr().out
    for name in ("bag", "experiment", "params", "sim"):
        assert f"  {name} " in out, out
    assert set(verbs("collabots_ros.cli")) == {"bag", "experiment", "params", "sim"}
    assert set(verbs("collabots_ros.cli.bag")) >= {"info", "recover"}
    assert main(["bag", "--help"]) == 0
    assert "info" in capsys.readouterr().out


def test_no_verb_and_unknown_verbs_are_one_line_and_exit_2(capsys):
    one_line(capsys, 2, [], "a verb is needed", "params")
    one_line(capsys, 2, ["fly"], "unknown verb 'fly'", "bag, experiment, params")
    one_line(capsys, 2, ["bag", "eat"], "collabots bag", "unknown verb 'eat'", "info")


def test_bad_arguments_are_one_line_and_exit_2_for_every_verb(capsys):
    one_line(capsys, 2, ["params", "kitchen"], "collabots params", "kitchen")
    one_line(capsys, 2, ["experiment", "ordering", "--seeds", "0"], "--seeds must be >= 1")
    one_line(capsys, 2, ["experiment", "ordering", "--targets", "a,b"], "--targets")
    one_line(capsys, 2, ["experiment", "ordering", "--bogus"], "unrecognized arguments: --bogus")
    one_line(capsys, 2, ["experiment", "trails", "--plan", "wall:fast"], "unknown condition 'fast'")
    one_line(capsys, 2, ["experiment", "trails", "--plan", "nowhere:on"], "scenario 'nowhere' not found")
    one_line(capsys, 2, ["experiment", "trails", "--seeds", "0"], "--seeds must name seeds >= 1")
    # the bag package's own parsers follow the same convention when run as verbs
    one_line(capsys, 2, ["bag", "info"], "collabots bag info", "required")
    one_line(capsys, 2, ["bag", "recover", "only-one"], "collabots bag recover")


def test_verb_help_exits_0(capsys):
    for argv in (["params", "--help"], ["experiment", "ordering", "--help"], ["bag", "info", "--help"]):
        assert main(argv) == 0, argv
        assert "usage:" in capsys.readouterr().out


def test_params_prints_the_tables(capsys):
    assert main(["params", "world"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("| world parameter | default | range | meaning |") and "| `real_time_factor` |" in out
    assert main(["params"]) == 0
    out = capsys.readouterr().out
    assert "| robot parameter |" in out and "| world parameter |" in out


def test_a_verb_or_sub_verb_is_one_file(tmp_path, monkeypatch, capsys):
    pkg = tmp_path / "demo_verbs"
    (pkg / "tool").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "_shared.py").write_text("HELP = 'not a verb'\n")
    (pkg / "greet.py").write_text(textwrap.dedent("""
        from collabots_ros.arguments import VerbParser
        HELP = "say hello"
        def main(argv):
            a = VerbParser(prog="demo greet").parse_args(argv)
            print("hello")
            return 0
    """))
    (pkg / "tool" / "__init__.py").write_text(textwrap.dedent("""
        from collabots_ros.cli import dispatch
        HELP = "tools"
        def main(argv):
            return dispatch("demo tool", __name__, argv)
    """))
    (pkg / "tool" / "render_all.py").write_text("HELP = 'render'\ndef main(argv):\n    print('rendered', argv)\n    return 0\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    assert set(verbs("demo_verbs")) == {"greet", "tool"}
    assert dispatch("demo", "demo_verbs", ["greet"]) == 0 and capsys.readouterr().out == "hello\n"
    assert dispatch("demo", "demo_verbs", ["tool", "render-all", "x"]) == 0
    assert capsys.readouterr().out == "rendered ['x']\n"
    with pytest.raises(SystemExit) as e:
        dispatch("demo", "demo_verbs", ["greet", "--loud"])
    assert e.value.code == 2 and capsys.readouterr().err == "demo greet: error: unrecognized arguments: --loud\n"


def test_the_console_entry_point_runs_as_a_module():
    r = subprocess.run([sys.executable, "-m", "collabots_ros.cli", "params", "nowhere"], capture_output=True,
                       text=True, timeout=60, check=False)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert [ln for ln in r.stderr.splitlines() if ln.strip()] == [
        "collabots params: error: unknown node 'nowhere' (robot, world)"]
