"""config/*.yaml and the parameter table in docs/parameters.md say exactly what the nodes declare."""
import sys
from pathlib import Path

import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tools"))
import sync_params


def test_config_and_the_parameter_table_match_declarations():
    for path, text in sync_params.expected().items():
        assert path.read_text() == text, f"{path.name} is stale: run .venv/bin/python tools/sync_params.py"


def test_config_files_are_valid_ros_params_files():
    from collabots_ros.specs.robot import BEHAVIOUR_PARAMS, ROBOT_PARAMS
    doc = yaml.safe_load((sync_params.ROOT / "config" / "robot.yaml").read_text())
    values = doc["/**"]["ros__parameters"]
    assert set(values) == {s.name for s in ROBOT_PARAMS + BEHAVIOUR_PARAMS} - {"robot_id"}
    for s in ROBOT_PARAMS + BEHAVIOUR_PARAMS:
        if s.name in values:
            assert values[s.name] == s.default, s.name


def test_every_tunable_is_a_robot_parameter_declared_once():
    import dataclasses

    from collabots_ros.behaviour.assembly import AssemblyParams
    from collabots_ros.behaviour.params import BehaviourParams
    from collabots_ros.core.pheromone import PheromoneParams
    from collabots_ros.specs.robot import (
        ASSEMBLY_PREFIX,
        BEHAVIOUR_PARAMS,
        ROBOT_PARAMS,
        SHARED_WITH_ASSEMBLY,
    )
    names = [s.name for s in ROBOT_PARAMS + BEHAVIOUR_PARAMS]
    assert len(names) == len(set(names)), "a parameter declared twice"
    for cls in (BehaviourParams, PheromoneParams):
        assert {f.name for f in dataclasses.fields(cls)} <= set(names), cls
    for f in dataclasses.fields(AssemblyParams):
        shared = f.name in SHARED_WITH_ASSEMBLY
        assert (f.name if shared else ASSEMBLY_PREFIX + f.name) in names, f.name
        if shared:  # one parameter feeds both: the two defaults must be the same value
            assert f.default == getattr(BehaviourParams(), f.name), f.name


def test_dataclass_from_round_trips_defaults_and_names_the_bad_field():
    import pytest

    from collabots_ros.behaviour.assembly import AssemblyParams
    from collabots_ros.behaviour.params import BehaviourParams
    from collabots_ros.node_params import ParameterError, dataclass_from, defaults_yaml
    from collabots_ros.specs.robot import (
        ASSEMBLY_PREFIX,
        BEHAVIOUR_PARAMS,
        ROBOT_PARAMS,
        SHARED_WITH_ASSEMBLY,
    )
    values = {s.name: s.default for s in ROBOT_PARAMS + BEHAVIOUR_PARAMS}
    assert dataclass_from(BehaviourParams, values) == BehaviourParams()  # perimeter_radius -1 -> derived (None)
    assert dataclass_from(AssemblyParams, values, ASSEMBLY_PREFIX, SHARED_WITH_ASSEMBLY) == AssemblyParams()
    got = dataclass_from(AssemblyParams, {**values, "max_omega": 2.5, "assembly_chirp_period": 3.0},
                         ASSEMBLY_PREFIX, SHARED_WITH_ASSEMBLY)
    assert (got.max_omega, got.chirp_period) == (2.5, 3.0)  # shared by name, own by prefix
    assert dataclass_from(AssemblyParams, {"chirp_period": 9.0}, ASSEMBLY_PREFIX).chirp_period == 1.0  # not behaviour's
    assert dataclass_from(BehaviourParams, {**values, "chirp_period": 3.0}).chirp_period == 3.0
    with pytest.raises(ParameterError, match="stop_distance"):
        dataclass_from(BehaviourParams, {**values, "stop_distance": 0.5})
    with pytest.raises(ParameterError, match="chain_min"):
        dataclass_from(AssemblyParams, {**values, "assembly_chain_min": 1}, ASSEMBLY_PREFIX)
    assert "read-only" not in defaults_yaml("robot", ROBOT_PARAMS)  # the mark is the table's, not the file's


def test_read_only_is_declared_in_the_descriptor_and_shown_in_the_table():
    from collabots_ros.specs.robot import BEHAVIOUR_PARAMS, ROBOT_PARAMS
    from collabots_ros.node_params import descriptor
    from collabots_ros.specs.world import PHYSICS_PARAMS, WORLD_NODE_PARAMS
    robot = {s.name: s for s in ROBOT_PARAMS + BEHAVIOUR_PARAMS}
    world = {s.name: s for s in WORLD_NODE_PARAMS + PHYSICS_PARAMS}
    for s in list(robot.values()) + list(world.values()):
        d = descriptor(s)
        assert d.read_only == s.read_only and s.description.endswith("(read-only)") == s.read_only, s.name
    assert {n for n, s in world.items() if not s.read_only} == {"real_time_factor"}
    assert not robot["comm_range"].read_only and not robot["filter_margin"].read_only
    assert not robot["max_speed"].read_only and not robot["stop_distance"].read_only
    for n in ("robot_id", "seed", "content_filter", "control_rate", "map_spacing", "rho", "evaporation_period",
              "pso_w", "grad_window", "probe_timeout", "robot_radius", "max_omega", "assembly_stuck_time"):
        assert robot[n].read_only, n


def test_the_harnesses_that_model_the_robot_parameter_take_its_default():
    """sim/ sits below the parameter tables, so the plug-in harness writes the robot's comm_range itself: held
    equal here, as the markers' Look, which reads the table."""
    from collabots_ros.sim.plugins import PluginRun
    from collabots_ros.specs.robot import DEFAULTS
    from collabots_ros.viz.markers import Look
    assert PluginRun.__dataclass_fields__["comm_range"].default == DEFAULTS["comm_range"] == Look().comm_range
