"""Controller.retune: behaviour parameters set at run time reach every layer; start-up copies refuse."""
import dataclasses

import numpy as np
import pytest

from collabots_ros.behaviour.controller import BehaviourParams, Controller


def test_retune_reaches_the_layers_and_refuses_what_was_copied_at_start():
    c = Controller(0, BehaviourParams(), np.random.default_rng(0))
    c.retune(dataclasses.replace(c.params, max_speed=0.05, avoid_distance=0.3))
    assert all(layer.params.max_speed == 0.05 for layer in c.layers if hasattr(layer, "params"))
    assert c.relay.params.avoid_distance == 0.3
    with pytest.raises(ValueError, match="pso_w"):
        c.retune(dataclasses.replace(c.params, pso_w=0.5))
    assert c.params.pso_w == BehaviourParams().pso_w
    for name in Controller.FIXED_AT_START:
        assert hasattr(c.params, name), name


def test_behaviour_params_are_validated_at_construction():
    with pytest.raises(ValueError, match="stop_distance"):
        BehaviourParams(stop_distance=0.2)
    with pytest.raises(ValueError, match="max_speed"):
        dataclasses.replace(BehaviourParams(), max_speed=-1.0)
