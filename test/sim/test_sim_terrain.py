"""The floor's heightfield alone (no pybullet): roughness, carved gaps, lip relief, flat zones."""
import numpy as np

from collabots_ros.sim.scenario import Scenario
from collabots_ros.sim.terrain import LIP_RELIEF, heightfield


def scenario(zones: list, roughness: float = 0.003) -> Scenario:
    return Scenario.from_dict({
        "name": "t", "arena": {"width": 6.0, "height": 3.0},
        "terrain": {"roughness": roughness, "resolution": 48, "difficult_zones": zones},
        "targets": [{"center": [5.0, 1.5], "radius": 0.5}], "robots": {"count": 1, "positions": [[1.0, 1.5]]}})


def test_roughness_is_the_amplitude_and_the_same_seed_gives_the_same_floor():
    h, cx, cy = heightfield(scenario([]))
    assert h.shape == (49, 49) and cx == 6.0 / 48 and cy == 3.0 / 48
    assert np.abs(h).max() <= 0.003 and h.std() > 0.001
    assert np.array_equal(h, heightfield(scenario([]))[0])
    assert np.all(heightfield(scenario([], roughness=0.0))[0] == 0.0)


def test_gap_is_carved_to_its_depth_with_sunk_lips_and_a_flat_surround():
    gap = {"kind": "gap", "center": [3.0, 1.5], "width": 0.2, "length": 3.0, "depth": 0.12, "axis": "x"}
    h, cx, _ = heightfield(scenario([gap]))
    xs = np.arange(h.shape[1]) * cx
    col = h[24]  # y = 1.5
    assert np.all(col[(xs > 2.9) & (xs < 3.1)] == -0.12)
    lips = (xs > 2.9 - 2 * cx) & (xs <= 2.9 - cx) | (xs >= 3.1 + cx) & (xs < 3.1 + 2 * cx)
    assert lips.any() and np.all(col[lips] <= -LIP_RELIEF)
    near = ((xs > 2.9 - 3 * cx) & (xs < 2.9 - 2 * cx)) | ((xs > 3.1 + 2 * cx) & (xs < 3.1 + 3 * cx))
    assert np.all(col[near] == 0.0)  # roughness cleared next to the zone
    assert np.abs(col[xs < 2.0]).max() > 0.0  # and kept away from it
