"""The installed share/collabots_ros/ holds what ros2 launch and the config lookups need: config/ and
launch/ as in the source tree, found through the ament index; setup.py's data_files install the same."""
import runpy
import sys
from pathlib import Path

import pytest
import setuptools

from collabots_ros import config_paths

ROOT = Path(__file__).resolve().parent.parent
TREES = ("config", "launch")


def source_files(top: str) -> set[str]:
    return {str(p.relative_to(ROOT)) for p in (ROOT / top).rglob("*")
            if p.is_file() and "__pycache__" not in p.parts and p.suffix != ".pyc"}


def test_share_found_through_the_ament_index_holds_config_and_launch(monkeypatch):
    monkeypatch.setenv("AMENT_PREFIX_PATH", sys.prefix)
    from ament_index_python.packages import get_package_share_directory
    share = Path(get_package_share_directory("collabots_ros"))
    assert share == Path(sys.prefix) / "share" / "collabots_ros"
    assert (share / "package.xml").read_bytes() == (ROOT / "package.xml").read_bytes()
    for top in TREES:
        want = source_files(top)
        assert want, top
        got = {str(p.relative_to(share)) for p in (share / top).rglob("*")
               if p.is_file() and "__pycache__" not in p.parts and p.suffix != ".pyc"}
        assert got == want, (top, sorted(want ^ got))
        for rel in want:  # the same content, not only the same names
            assert (share / rel).read_bytes() == (ROOT / rel).read_bytes(), rel


def test_config_lookups_go_through_the_index_then_the_source_tree(monkeypatch, tmp_path):
    monkeypatch.setenv("AMENT_PREFIX_PATH", sys.prefix)
    assert config_paths.share_dir() == Path(sys.prefix) / "share" / "collabots_ros"
    assert config_paths.find_config("robot.yaml").read_bytes() == (ROOT / "config" / "robot.yaml").read_bytes()
    assert config_paths.find_scenario("gap").name == "gap.yaml"
    # another prefix on the index, holding its own config: that one is found first
    other = tmp_path / "prefix"
    (other / "share" / "ament_index" / "resource_index" / "packages").mkdir(parents=True)
    (other / "share" / "ament_index" / "resource_index" / "packages" / "collabots_ros").write_text("")
    (other / "share" / "collabots_ros" / "config").mkdir(parents=True)
    (other / "share" / "collabots_ros" / "config" / "robot.yaml").write_text("/**: {ros__parameters: {}}\n")
    monkeypatch.setenv("AMENT_PREFIX_PATH", f"{other}:{sys.prefix}")
    assert config_paths.find_config("robot.yaml") == other / "share" / "collabots_ros" / "config" / "robot.yaml"
    assert config_paths.find_config("world.yaml").read_bytes() == (ROOT / "config" / "world.yaml").read_bytes()


def test_setup_py_data_files_install_every_config_and_launch_file(monkeypatch):
    seen = {}
    monkeypatch.setattr(setuptools, "setup", lambda **kw: seen.update(kw))
    monkeypatch.chdir(ROOT)
    runpy.run_path(str(ROOT / "setup.py"))
    installed = {str(Path(d) / Path(f).name): f for d, files in seen["data_files"] for f in files}
    assert installed["share/collabots_ros/package.xml"] == "package.xml"
    assert installed["share/ament_index/resource_index/packages/collabots_ros"] == "resource/collabots_ros"
    for top in TREES:
        for rel in source_files(top):
            assert installed.get(f"share/collabots_ros/{rel}") == rel, rel


def test_launch_file_names_only_config_files_that_are_installed(monkeypatch, tmp_path):
    """The launch file's plan (collabots_ros/launch_plan.py) finds its params files and scenario through the
    ament index: in an install, the share directory's."""
    from collabots_ros.launch_plan import plan
    monkeypatch.setenv("AMENT_PREFIX_PATH", sys.prefix)
    share = config_paths.share_dir()
    files = {arg for p in plan({"out": str(tmp_path / "out")}, 77) for flag, arg in zip(p.cmd, p.cmd[1:])
             if flag == "--params-file"}
    files |= {arg.split(":=", 1)[1] for p in plan({"out": str(tmp_path / "out")}, 77) for arg in p.cmd
              if arg.startswith("scenario:=")}
    assert {Path(f).name for f in files} >= {"world.yaml", "robot.yaml", "markers.yaml", "default.yaml"}, files
    for f in files:
        assert Path(f).is_file() and Path(f).is_relative_to(share), (f, share)


if __name__ == "__main__":
    sys.exit(pytest.main([__file__, "-q"]))


def bootstrap_module(monkeypatch, venv: Path):
    import importlib.util
    spec = importlib.util.spec_from_file_location("collabots_bootstrap", ROOT / "tools" / "bootstrap.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    monkeypatch.setattr(mod, "VENV", venv)
    return mod


def test_setup_links_share_files_idempotently_replacing_a_copy_and_an_old_directory_link(monkeypatch, tmp_path,
                                                                                        capsys):
    boot = bootstrap_module(monkeypatch, tmp_path / "venv")
    share = tmp_path / "venv" / "share" / "collabots_ros"
    (share / "config").mkdir(parents=True)
    (share / "config" / "stale.yaml").write_text("old copy\n")  # a file no longer in the source tree
    (share / "config" / "robot.yaml").write_text("old copy\n")  # a copy where a link belongs
    (share / "launch").symlink_to(ROOT / "launch", target_is_directory=True)  # the older layout
    boot.ensure_share()
    assert "linked" in capsys.readouterr().out
    for top in TREES:
        assert (share / top).is_dir() and not (share / top).is_symlink()
        for rel in source_files(top):
            assert (share / rel).is_symlink() and (share / rel).resolve() == (ROOT / rel).resolve(), rel
    assert not (share / "config" / "stale.yaml").exists()
    boot.ensure_share()  # nothing to do the second time, and nothing said
    assert capsys.readouterr().out == ""


def test_setup_pip_is_quiet_unless_it_fails(monkeypatch, capfd):
    boot = bootstrap_module(monkeypatch, Path(sys.prefix))
    boot.pip(["--version"], "pip --version")
    out, err = capfd.readouterr()
    assert out == "" and err == ""
    with pytest.raises(boot.SetupError, match="pip no-such-command failed"):
        boot.pip(["no-such-command"], "pip no-such-command")
    assert "unknown command" in capfd.readouterr().err


def test_share_walked_as_ros2launch_walks_it_finds_every_launch_and_config_file():
    """ros2launch looks for `ros2 launch collabots_ros swarm.launch.py` by os.walk over share/collabots_ros,
    which does not follow links to directories: the set-up lays share/ out as colcon's --symlink-install does
    (real directories, a link per file), so that the walk reaches every file."""
    import os
    share = Path(sys.prefix) / "share" / "collabots_ros"
    walked = {str(Path(d, f).relative_to(share)) for d, _, files in os.walk(share) for f in files}
    for top in TREES:
        assert not (share / top).is_symlink(), f"share/collabots_ros/{top} is a directory link: os.walk skips it"
        missing = source_files(top) - walked
        assert not missing, f"os.walk of share/ does not find {sorted(missing)}"
    assert "launch/swarm.launch.py" in walked
