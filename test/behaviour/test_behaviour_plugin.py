"""The controller plug-in API (behaviour/plugin.py): finding a plug-in (name, module:Class, file.py:Class, an
installed package's entry point), its parameters, the checks on what it returns, and every shipped example
reaching its metric's documented threshold in the kinematic loop without ROS (sim/plugins.py)."""
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from collabots_ros.behaviour.params import BehaviourParams
from collabots_ros.behaviour.perception import Action, Perception
from collabots_ros.behaviour.plugin import (
    BUILTIN,
    Guarded,
    PluginError,
    bad_action,
    load_plugin,
    params_from,
    specs_of,
)
from collabots_ros.metrics.patterns import METRICS, largest_cluster, nearest_neighbour, polarisation
from collabots_ros.sim.plugins import PluginRun, scenario_named

EXAMPLES = [("dispersion", "open", 30.0), ("aggregation", "scatter", 40.0), ("flocking", "open", 30.0),
            ("random_walk", "open", 30.0), ("majority", "two_targets", 40.0)]

FLOCK = '''
from collabots_ros.behaviour.perception import Action
from collabots_ros.behaviour.plugin import Plugin

class Spin(Plugin):
    def step(self, p):
        return Action(0.0, 0.5, layer=1)
'''


def test_a_plugin_is_found_by_name_module_class_file_and_entry_point(tmp_path, monkeypatch):
    assert load_plugin("flocking").__name__ == "Flocking"
    assert load_plugin("collabots_ros.examples.dispersion:Dispersion").metric == "nearest_neighbour"
    (tmp_path / "spin.py").write_text(FLOCK)
    assert load_plugin(f"{tmp_path / 'spin.py'}:Spin").__name__ == "Spin"
    # an installed package registers its plug-ins in the entry-point group collabots_ros.controllers
    pkg = tmp_path / "site"
    (pkg / "mypkg").mkdir(parents=True)
    (pkg / "mypkg" / "__init__.py").write_text("")
    (pkg / "mypkg" / "spin.py").write_text(FLOCK)
    dist = pkg / "mypkg-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: mypkg\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text("[collabots_ros.controllers]\nspinner = mypkg.spin:Spin\n")
    monkeypatch.syspath_prepend(str(pkg))
    assert load_plugin("spinner").__module__ == "mypkg.spin"
    sys.modules.pop("mypkg.spin", None)
    sys.modules.pop("mypkg", None)


@pytest.mark.parametrize("spec, words", [
    ("nope", "no such plug-in"), ("no_such_module:X", "module 'no_such_module' not found"),
    ("collabots_ros.examples.flocking:Nope", "has no Nope"), ("/nonexistent/x.py:A", "no file"),
    ("collabots_ros.behaviour.plugin:GROUP", "not a plug-in class"), ("", "empty")])
def test_a_plugin_that_is_not_there_is_one_line_naming_it(spec, words):
    with pytest.raises(PluginError) as e:
        load_plugin(spec)
    assert words in str(e.value) and "\n" not in str(e.value)


def test_a_plugins_parameters_come_from_its_own_spec():
    cls = load_plugin("majority")
    specs = {s.name: s for s in specs_of(cls)}
    assert set(specs) == {"majority_" + n for n in ("a_x", "a_y", "b_x", "b_y", "dissemination", "speed", "patience")}
    assert specs["majority_a_x"].read_only and not specs["majority_speed"].read_only
    prm = params_from(cls, {"majority_speed": 0.1, "speed": 9.0})
    assert prm.speed == 0.1 and prm.a_x == cls.Params().a_x
    assert specs_of(load_plugin("paper")) == []  # the paper's are the robot's behaviour parameters


def _perception(t=1.0) -> Perception:
    return Perception(t=t, x=1.0, y=1.0, yaw=0.0)


@pytest.mark.parametrize("action, words", [
    (Action(math.nan, 0.0, 1), "Action.v is nan"), (Action(0.0, math.inf, 1), "Action.omega is inf"),
    (Action(0.5, 0.0, 1), "beyond the body's limit"), (Action(0.0, 0.0, 300), "Action.layer"),
    ("fast", "not an Action"), (Action(0.0, 0.0, 1, chirps=[1]), "ChirpOut")])
def test_a_bad_action_is_named(action, words):
    assert words in bad_action(action, BehaviourParams())
    assert bad_action(Action(0.2, -1.5, 4), BehaviourParams()) is None


class Raises:
    calls = 0

    def step(self, p):
        self.calls += 1
        raise ZeroDivisionError("division by zero")


def test_a_plugin_that_raises_stops_its_robot_with_one_line():
    g = Guarded(Raises(), "mod:Raises", 7, BehaviourParams())
    a, err = g.step(_perception(3.25))
    assert (a.v, a.omega) == (0.0, 0.0)
    assert err == ("controller mod:Raises failed on robot 7 at sim 3.2 s: raised ZeroDivisionError: division by "
                   "zero; robot stopped")
    a, err = g.step(_perception(3.35))  # not called again: the robot stays stopped
    assert err is None and (a.v, a.omega) == (0.0, 0.0) and g.plugin.calls == 1


def test_metrics_of_known_configurations():
    assert nearest_neighbour(np.array([[0, 0], [1, 0], [3, 0]])) == pytest.approx((1 + 1 + 2) / 3)
    assert largest_cluster(np.array([[0, 0], [0.2, 0], [0.4, 0], [2, 2]])) == 0.75
    assert polarisation(np.array([0.1, 0.1, 0.1])) == pytest.approx(1.0)
    assert polarisation(np.array([0.0, math.pi])) == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("name, scenario, duration", EXAMPLES)
def test_every_example_reaches_its_threshold_in_the_kinematic_loop(name, scenario, duration):
    what, _, threshold, at_least = METRICS[load_plugin(name).metric]
    for seed in (1, 2, 3):
        r = PluginRun(name, scenario_named(scenario), seed=seed)
        s = r.run(duration)
        first = r.meter.series[0][1]
        assert s["reached"] and not s["errors"], (name, seed, s)
        if name != "majority":  # it got there from a start that was not there yet
            assert (first < threshold) if at_least else (first > threshold), (name, first)
        else:
            assert s["accuracy"] == 1.0 and s["value"] <= threshold, s


BROKEN = Path(__file__).resolve().parents[1] / "data" / "broken_plugin.py"  # fails on purpose


def test_a_failing_plugin_stops_its_robots_only_in_the_loop(tmp_path, capsys):
    r = PluginRun(f"{BROKEN}:Broken", scenario_named("open"), seed=1)
    s = r.run(20.0)
    spec = f"{BROKEN}:Broken"
    assert len(s["errors"]) == 2 and s["errors"][0].startswith(f"controller {spec} failed on robot 3 at sim 2.")
    assert s["errors"][0].endswith(" s: raised RuntimeError: boom; robot stopped")
    assert "on robot 5" in s["errors"][1] and "Action.v is nan" in s["errors"][1]
    assert capsys.readouterr().err.count("robot stopped") == 2
    assert np.allclose(r.bodies.vel[[3, 5]], 0.0) and s["value"] > 0.8  # the others dispersed all the same


def test_every_builtin_is_a_plugin():
    for name in BUILTIN:
        assert callable(load_plugin(name).step)
