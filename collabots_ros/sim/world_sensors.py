"""The World's sensor readings (sim.physics.World inherits them): odometry, light, ground, proximity rays and
the cliff sensor, one robot or many at once (the many in one pybullet call where there is one). The formulas
are sim.sensors; these read the bodies' states the World caches once per step (World._states)."""
from __future__ import annotations

import math

import numpy as np
import pybullet as p

from collabots_ros.sim import sensors

_RAY_BATCH = 8192  # stay below pybullet's per-call ray limit


class WorldSensors:
    """Sensor reads over the World's state: params, scenario, ray_angles, _cid, _wall_top, _check, _states,
    ground_truth and ground_truth_all are the World's (physics.py)."""

    def _ids(self, robot_ids: list[int] | np.ndarray) -> np.ndarray:
        ids = np.array([int(r) for r in robot_ids], dtype=int)
        for rid in ids.tolist():
            self._check(rid)
        return ids

    def odometry(self, robot_id: int, rng: np.random.Generator) -> tuple[float, float, float, float, float, float]:
        """ground_truth + N(0, odom_noise) on every component (m, rad, m/s, rad/s)."""
        gt = np.array(self.ground_truth(robot_id))
        noisy = gt + rng.normal(0.0, self.params.odom_noise, 6) if self.params.odom_noise > 0 else gt
        noisy[2] = math.atan2(math.sin(noisy[2]), math.cos(noisy[2]))
        return tuple(float(v) for v in noisy)  # type: ignore[return-value]

    def odometry_many(self, robot_ids: list[int] | np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """(len(ids), 6) odometry rows (x, y, yaw, vx, vy, omega), each ground truth + N(0, odom_noise)."""
        ids = self._ids(robot_ids)
        gt = self.ground_truth_all()[ids]
        noisy = gt + rng.normal(0.0, self.params.odom_noise, gt.shape) if self.params.odom_noise > 0 else gt
        noisy[:, 2] = np.arctan2(np.sin(noisy[:, 2]), np.cos(noisy[:, 2]))
        return noisy

    def light(self, robot_id: int, rng: np.random.Generator) -> float:
        """Strongest target light at the top of the body: I = intensity / (1 + (d/d0)^2) + noise, >= 0."""
        self._check(robot_id)
        st, rid = self._states(), int(robot_id)
        rot = p.getMatrixFromQuaternion(st.quat[rid].tolist())
        ez = np.array([rot[2], rot[5], rot[8]])
        i = sensors.light_intensity(st.pos[rid] + ez * self.params.robot_height / 2, self.scenario.targets)
        if self.params.light_noise > 0:
            i += float(rng.normal(0.0, self.params.light_noise))
        return max(0.0, i)

    def light_many(self, robot_ids: list[int] | np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """(len(ids),) light readings (see light), one noise draw per robot."""
        ids = self._ids(robot_ids)
        st = self._states()
        top = st.pos[ids] + st.rot[ids][:, :, 2] * self.params.robot_height / 2  # the sensor on the body's top
        i = sensors.light_intensities(top, self.scenario.targets)
        if self.params.light_noise > 0:
            i = i + rng.normal(0.0, self.params.light_noise, len(ids))
        return np.maximum(i, 0.0)

    def ground(self, robot_id: int) -> bool:
        """Ground sensor: the body's centre is over a target disc."""
        x, y, *_ = self.ground_truth(robot_id)
        return sensors.in_target((x, y), self.scenario.targets)

    def ground_many(self, robot_ids: list[int] | np.ndarray) -> np.ndarray:
        """(len(ids),) bool ground sensor readings."""
        ids = self._ids(robot_ids)
        return sensors.in_targets(self._states().pos[ids, :2], self.scenario.targets)

    def proximity(self, robot_id: int, rng: np.random.Generator) -> np.ndarray:
        """(proximity_rays,) ranges from the body's edge; proximity_range where nothing was hit."""
        return self.proximity_many([robot_id], rng)[0]

    def proximity_many(self, robot_ids: list[int] | np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """(len(ids), proximity_rays) ranges, all rays of all robots in one rayTestBatch."""
        pr, c = self.params, self._cid
        ids = self._ids(robot_ids)
        if len(ids) == 0:
            return np.zeros((0, len(self.ray_angles)))
        st = self._states()
        start, end = sensors.ray_segments(st.pos[ids], st.rot[ids], self.ray_angles,
                                          pr.robot_radius + sensors.RAY_OFFSET, pr.proximity_range)
        frac = np.ones(len(start))
        for lo in range(0, len(start), _RAY_BATCH):
            hits = p.rayTestBatch(start[lo:lo + _RAY_BATCH].tolist(), end[lo:lo + _RAY_BATCH].tolist(),
                                  physicsClientId=c)
            frac[lo:lo + len(hits)] = [h[2] if h[0] >= 0 else 1.0 for h in hits]
        ranges = frac * pr.proximity_range
        out = sensors.noisy_ranges(ranges, pr.proximity_noise, pr.proximity_range, rng)
        return out.reshape(len(ids), len(self.ray_angles))

    def cliff(self, robot_id: int) -> float:
        """Cliff (drop) sensor: floor distance below the bottom face, cliff_ahead m in front (0 = flat)."""
        return float(self.cliff_many([robot_id])[0])

    def cliff_many(self, robot_ids: list[int] | np.ndarray) -> np.ndarray:
        """(len(ids),) drops in [0, cliff_range] m, all rays in one rayTestBatch; cliff_range = no floor."""
        pr, c = self.params, self._cid
        ids = self._ids(robot_ids)
        if len(ids) == 0:
            return np.zeros(0)
        st = self._states()
        # start above every wall and obstacle: a ray begun inside a wall sees nothing and read a false drop
        # there; a top above the bottom face (wall, obstacle, robot ahead) reads 0, no drop
        lift = self._wall_top + 1.0
        start, end = sensors.cliff_segments(st.pos[ids], st.rot[ids], pr.cliff_ahead,
                                            pr.robot_height / 2, lift, pr.cliff_range)
        out = np.full(len(ids), pr.cliff_range)
        for lo in range(0, len(ids), _RAY_BATCH):
            hits = p.rayTestBatch(start[lo:lo + _RAY_BATCH].tolist(), end[lo:lo + _RAY_BATCH].tolist(),
                                  physicsClientId=c)
            for k, h in enumerate(hits):
                if h[0] >= 0:
                    out[lo + k] = h[2] * (lift + pr.cliff_range) - lift
        return np.clip(out, 0.0, pr.cliff_range)
