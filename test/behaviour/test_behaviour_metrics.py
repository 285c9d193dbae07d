"""Formation metrics against hand-computed values."""
import math

import numpy as np
import pytest

from collabots_ros.metrics.formation import (
    ORDERING_BINS, PAPER_TABLE1, format_table, mean_speed, mean_velocity_magnitude, ordering_bin,
    ordering_factor, ordering_table, ring_matches,
)


def ring(angles, radius=1.0, center=(0.0, 0.0)):
    a = np.asarray(angles, dtype=float)
    return np.c_[center[0] + radius * np.cos(a), center[1] + radius * np.sin(a)]


def test_perfect_square_ring_is_fully_ordered():
    pos = ring([0, math.pi / 2, math.pi, 3 * math.pi / 2], center=(2.0, -1.0))
    assert ordering_factor(pos, (2.0, -1.0), 1.0, 0.05, 0.1) == 1.0


def test_one_robot_off_the_ring_breaks_its_neighbours_gaps():
    pos = ring([0, math.pi / 2, math.pi, 3 * math.pi / 2])
    pos[3] *= 2.0  # off the ring radially
    # on ring: 0, pi/2, pi; gaps 0->pi/2 = pi/2, pi/2->pi = pi/2, pi->0 = pi; expected pi/2
    m = ring_matches(pos, (0, 0), 1.0, 0.05, 0.1)
    assert m.tolist() == [False, True, False, False]
    assert ordering_factor(pos, (0, 0), 1.0, 0.05, 0.1) == pytest.approx(0.25)


def test_tolerances_are_inclusive_edges():
    pos = ring([0, math.pi / 2, math.pi, 3 * math.pi / 2])
    pos[0] = (1.04, 0.0)  # radial error 0.04 within 0.05
    assert ordering_factor(pos, (0, 0), 1.0, 0.05, 0.1) == 1.0
    assert ordering_factor(pos, (0, 0), 1.0, 0.03, 0.1) == 0.25  # only the robot opposite keeps pi/2 gaps
    # rotate one robot by 0.08 rad: its gaps are pi/2 +- 0.08, neighbours' one gap too
    pos2 = ring([0.08, math.pi / 2, math.pi, 3 * math.pi / 2])
    assert ordering_factor(pos2, (0, 0), 1.0, 0.05, 0.1) == 1.0
    assert ordering_factor(pos2, (0, 0), 1.0, 0.05, 0.05) == pytest.approx(0.25)


def test_single_robot_and_expected_spacing_counts_everyone():
    assert ordering_factor(ring([0.3]), (0, 0), 1.0, 0.01, 0.01) == 1.0
    # 3 robots evenly on the ring but N = 4 (one far away): spacing 2pi/3 != 2pi/4
    pos = np.vstack([ring([0, 2 * math.pi / 3, 4 * math.pi / 3]), [[10.0, 10.0]]])
    assert ordering_factor(pos, (0, 0), 1.0, 0.05, 0.2) == 0.0


def test_mean_velocity_magnitude_and_speed():
    v = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 2.0]])
    assert mean_velocity_magnitude(v) == pytest.approx(2.0 / 3.0)
    assert mean_speed(v) == pytest.approx(4.0 / 3.0)
    # a ring circling in place: |V| = 0 but robots move
    circ = np.array([[0.0, 1.0], [-1.0, 0.0], [0.0, -1.0], [1.0, 0.0]])
    assert mean_velocity_magnitude(circ) == pytest.approx(0.0, abs=1e-12)
    assert mean_speed(circ) == pytest.approx(1.0)


def test_ordering_bins_and_table():
    assert [ordering_bin(d) for d in (0.0, 0.074, 0.075, 0.12, 0.2, 0.3, 0.36, 0.375, 0.40, 0.4001, 1.0)] == [
        0, 0, 1, 1, 3, 4, 5, 6, 6, 7, 7]
    rows = ordering_table([(0.05, 0.8), (0.06, 0.6), (0.40, 0.01), (0.9, 0.0), (0.5, 0.2)])
    assert [r.label for r in rows] == [label for label, _ in PAPER_TABLE1]
    assert rows[0].n == 2 and rows[0].mean_v == pytest.approx(0.7)
    assert rows[6].n == 1 and rows[6].mean_v == pytest.approx(0.01)
    assert rows[7].n == 2 and rows[7].mean_v == pytest.approx(0.1)
    assert math.isnan(rows[2].mean_v) and rows[2].n == 0
    assert rows[2].paper_v == 0.81 and rows[7].paper_v == 0.0
    assert "| 0.05 |" in format_table(rows)
    assert len(ORDERING_BINS) == len(PAPER_TABLE1) == 8


def test_paper_table_values():
    assert dict(PAPER_TABLE1) == {"0.05": 0.9, "0.10": 0.86, "0.15": 0.81, "0.20": 0.73, "0.30": 0.62,
                                  "0.35": 0.41, "0.40": 0.001, ">0.40": 0.0}


@pytest.mark.parametrize("bad", [np.zeros((0, 2)), np.zeros((3, 3)), np.array([[np.nan, 0.0]])])
def test_bad_input_raises(bad):
    with pytest.raises(ValueError, match="positions"):
        ordering_factor(bad, (0, 0), 1.0, 0.1, 0.1)
    with pytest.raises(ValueError, match="velocities"):
        mean_velocity_magnitude(bad)


def test_bad_parameters_raise():
    with pytest.raises(ValueError, match="radius"):
        ordering_factor(ring([0]), (0, 0), 0.0, 0.1, 0.1)
    with pytest.raises(ValueError, match="ordering_table"):
        ordering_table([(1.5, 0.0)])
