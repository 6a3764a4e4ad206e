"""Monte Carlo localisation on an occupancy grid (augmented MCL).

- Motion: the odometry motion model (rotation, translation, rotation) with four alphas,
  Thrun, Burgard, Fox, *Probabilistic Robotics* (PR) Table 5.6, in the variance form that
  ROS AMCL uses; a backward move is treated as a negative translation.
- Sensor: the likelihood field model (PR 6.4): each beam end point scores
  ``z_hit * N(dist to nearest obstacle; 0, sigma) + z_rand / range_max``, over an evenly
  spaced subset of the beams; beams at the maximum range are skipped. Beams are not
  independent, so the summed log-likelihood is tempered (``temperature`` < 1), as AMCL
  tempers its own.
- Beams the map cannot explain from where the robot is: a beam that reads ``short_gate_m`` or
  more shorter than the map says along it, from a converged estimate, ended on something the
  map lacks (a box, a fruit, a person) and is left out of the weighting, unless most beams
  are (then the estimate itself is in doubt). Its likelihood-field score would favour poses
  that put it on a mapped wall, and the cloud would move there (the idea of the beam model's
  short readings, PR 6.3, decided once at the estimate instead of per particle).
- Resampling: systematic (low variance), when the effective sample size falls under a
  share of the particles; the cumulative sum is guarded against round-off.
- Recovery: augmented MCL (PR Table 8.3): short- and long-term averages of the measurement
  likelihood; while the short one falls under the long one, random particles are injected.
  They are drawn the way Mixture MCL's dual proposal draws them (Thrun, Fox, Burgard,
  Dellaert 2001): many uniform candidates, importance-resampled by how well they explain the
  current scan, so that a kidnapped robot is found in a few updates rather than by chance;
  half of them are drawn about the current estimate instead, for the commoner case of a
  robot pushed a little off its odometry (a bump), which look-alike places elsewhere in the
  house would otherwise win.
- Estimate: the weighted mean (circular for the heading) of the strongest cluster, with the
  covariance of that cluster.

Units: metres and radians, map frame. Every random draw uses the ``rng`` given.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit
from numpy.typing import NDArray
from scipy import ndimage

from navigation.occupancy_grid import OccupancyGrid


@dataclass(frozen=True)
class MotionNoise:
    """Odometry model noise (PR's alphas; AMCL's odom_alpha1..4).

    Attributes:
        rot_from_rot: Rotation variance per rotation squared.
        rot_from_trans: Rotation variance per translation squared.
        trans_from_trans: Translation variance per translation squared.
        trans_from_rot: Translation variance per rotation squared.
    """

    rot_from_rot: float = 0.02
    rot_from_trans: float = 0.02
    trans_from_trans: float = 0.02
    trans_from_rot: float = 0.005


@dataclass(frozen=True)
class SensorModel:
    """Likelihood-field parameters.

    Attributes:
        beams: How many beams of each scan to use (evenly spaced).
        sigma_hit_m: Standard deviation of the hit likelihood around obstacles.
        z_hit: Weight of the hit term.
        z_rand: Weight of the uniform term.
        max_range_m: Beams at or beyond this are skipped; also the uniform term's range.
        temperature: Exponent on the beams' joint likelihood (correlated beams).
        expected_fit: Per-beam likelihood (geometric mean) that a well-localised robot
            reaches; the long-term average starts there after an initialisation, so a cloud
            that settles on a look-alike place, which fits worse than the true pose, keeps
            injecting random particles until it finds the right one.
        lidar_offset_m: Lidar position in the robot frame (x forward, y left).
        short_gate_m: A beam this much shorter than the map's range along it from the
            estimate is left out of the weighting (0: never).
        short_gate_share: ... unless more than this share of the beams are.
        short_gate_spread_m: ... or the estimate's cluster spreads wider than this (its
            position's standard deviation), as after a global initialisation.
    """

    beams: int = 60
    sigma_hit_m: float = 0.08
    z_hit: float = 0.9
    z_rand: float = 0.1
    max_range_m: float = 12.0
    temperature: float = 0.25
    expected_fit: float = 0.6
    lidar_offset_m: tuple[float, float] = (0.17, 0.0)
    short_gate_m: float = 0.3
    short_gate_share: float = 0.8
    short_gate_spread_m: float = 0.3


@dataclass(frozen=True)
class FilterConfig:
    """Particle filter settings.

    Attributes:
        particles: Number of particles.
        global_particles: Number of particles right after a global initialisation.
        resample_ess_share: Resample when the effective sample size falls under this share.
        alpha_slow: Long-term likelihood average rate (augmented MCL).
        alpha_fast: Short-term likelihood average rate (augmented MCL).
        recovery_std: Spread (x m, y m, yaw rad) of the half of the injected particles drawn
            about the current estimate; the other half are drawn where the scan fits.
        motion: Motion noise.
        sensor: Sensor model.
    """

    particles: int = 2000
    global_particles: int = 10000
    resample_ess_share: float = 0.5
    alpha_slow: float = 0.002
    alpha_fast: float = 0.1
    recovery_std: tuple[float, float, float] = (0.25, 0.25, 0.35)
    motion: MotionNoise = field(default_factory=MotionNoise)
    sensor: SensorModel = field(default_factory=SensorModel)


def systematic_resample(weights: NDArray[np.floating], rng: np.random.Generator
                        ) -> NDArray[np.int64]:
    """Low-variance resampling: indexes of the particles to keep, one per particle.

    Args:
        weights: (N,) non-negative weights summing to 1 (they are renormalised).
        rng: Random source (one uniform draw).

    Returns:
        (N,) indexes, sorted.
    """
    w = np.asarray(weights, dtype=np.float64)
    n = len(w)
    cumulative = np.cumsum(w / w.sum())
    cumulative[-1] = 1.0  # round-off must not leave the last position unmatched
    positions = (rng.random() + np.arange(n)) / n
    return np.asarray(np.searchsorted(cumulative, positions, side="right"), dtype=np.int64)


def effective_sample_size(weights: NDArray[np.floating]) -> float:
    """1 / sum(w^2) of normalised weights."""
    w = np.asarray(weights, dtype=np.float64)
    return float(1.0 / np.sum((w / w.sum()) ** 2))


def _wrap(angle: NDArray[np.float64] | float) -> NDArray[np.float64]:
    return np.asarray((np.asarray(angle) + np.pi) % (2 * np.pi) - np.pi)


class LikelihoodField:
    """Per-cell log-likelihood of a beam ending there, from the distance to obstacles.

    Args:
        grid: The map.
        sensor: Sensor model parameters.
    """

    def __init__(self, grid: OccupancyGrid, sensor: SensorModel) -> None:
        self.grid = grid
        occupied = grid.occupied
        dist = ndimage.distance_transform_edt(~occupied) * grid.resolution_m
        uniform = sensor.z_rand / sensor.max_range_m
        # Every cell by its distance to the nearest obstacle, never-observed ones too (as in
        # AMCL): a beam that ends just inside a table's unseen inside hit the table.
        p = sensor.z_hit * np.exp(-0.5 * (dist / sensor.sigma_hit_m) ** 2) + uniform
        self.log_p = np.log(p).astype(np.float32).reshape(-1)
        self.log_p_outside = float(np.log(uniform))
        self.rows, self.cols = grid.shape
        self.inv_res = 1.0 / grid.resolution_m
        self.origin = grid.origin_xy_m


@njit(cache=True)
def _beam_log_likelihoods(particles: NDArray[np.float64], bx: NDArray[np.float64],
                          by: NDArray[np.float64], ox: float, oy: float,
                          log_p: NDArray[np.float32], log_p_outside: float, rows: int,
                          cols: int, x0: float, y0: float, inv_res: float
                          ) -> NDArray[np.float64]:
    """Sum over beams of the field's log-likelihood at each beam's end point, per particle.

    ``bx, by`` are the end points in the lidar frame; ``(ox, oy)`` the lidar in the robot.
    """
    n, m = particles.shape[0], bx.shape[0]
    out = np.empty(n)
    for i in range(n):
        c, s = math.cos(particles[i, 2]), math.sin(particles[i, 2])
        sx = particles[i, 0] + c * ox - s * oy
        sy = particles[i, 1] + s * ox + c * oy
        total = 0.0
        for j in range(m):
            col = math.floor((sx + c * bx[j] - s * by[j] - x0) * inv_res)
            row = math.floor((sy + s * bx[j] + c * by[j] - y0) * inv_res)
            if 0 <= row < rows and 0 <= col < cols:
                total += log_p[row * cols + col]
            else:
                total += log_p_outside
        out[i] = total
    return out


@njit(cache=True)
def _expected_ranges(x: float, y: float, headings: NDArray[np.float64],
                     occupied: NDArray[np.bool_], x0: float, y0: float, res: float,
                     max_range: float) -> NDArray[np.float64]:
    """The map's range along each heading from (x, y): the first occupied cell, half-cell steps."""
    out = np.full(headings.shape[0], max_range)
    rows, cols = occupied.shape
    for k in range(headings.shape[0]):
        c, s = math.cos(headings[k]), math.sin(headings[k])
        t = res / 2
        while t < max_range:
            col = math.floor((x + c * t - x0) / res)
            row = math.floor((y + s * t - y0) / res)
            if row < 0 or row >= rows or col < 0 or col >= cols:
                break
            if occupied[row, col]:
                out[k] = t
                break
            t += res / 2
    return out


class ParticleFilter:
    """Augmented Monte Carlo localisation.

    Args:
        grid: The occupancy grid to localise on.
        rng: Random source for every draw.
        config: Settings.
    """

    def __init__(self, grid: OccupancyGrid, rng: np.random.Generator,
                 config: FilterConfig | None = None) -> None:
        self.config = config or FilterConfig()
        self.rng = rng
        self.grid = grid
        self.field = LikelihoodField(grid, self.config.sensor)
        free = np.argwhere(grid.free)
        if len(free) == 0:
            raise ValueError("the map has no free cells to localise in")
        self._free_cells = free
        n = self.config.particles
        self.particles = np.zeros((n, 3))
        self.weights = np.full(n, 1.0 / n)
        self.w_slow = self.w_fast = self.config.sensor.expected_fit
        self.updates = 0
        self.resampled = False
        self._scan: tuple[NDArray[np.floating], NDArray[np.floating]] = (np.zeros(0), np.zeros(0))

    # ------------------------------------------------------------------ initialisation

    def initialise_pose(self, x_m: float, y_m: float, yaw_rad: float,
                        std: tuple[float, float, float] = (0.1, 0.1, 0.1)) -> None:
        """Particles around a known pose (Gaussian, std in m, m, rad)."""
        n = self.config.particles
        self.particles = np.column_stack([
            self.rng.normal(x_m, std[0], n),
            self.rng.normal(y_m, std[1], n),
            _wrap(self.rng.normal(yaw_rad, std[2], n)),
        ])
        self.weights = np.full(n, 1.0 / n)
        self._reset_averages()

    def _reset_averages(self) -> None:
        self.w_slow = self.w_fast = self.config.sensor.expected_fit

    def initialise_global(self, particles: int | None = None) -> None:
        """Particles uniform over the map's free space and all headings.

        Args:
            particles: How many to start with (default: ``global_particles``). The cloud
                shrinks back to ``particles`` once it has converged, as KLD sampling would.
        """
        n = particles or self.config.global_particles
        self.particles = self._random_poses(n)
        self.weights = np.full(n, 1.0 / n)
        self._reset_averages()

    def _random_poses(self, count: int) -> NDArray[np.float64]:
        cells = self._free_cells[self.rng.integers(len(self._free_cells), size=count)]
        res, (ox, oy) = self.grid.resolution_m, self.grid.origin_xy_m
        jitter = self.rng.random((count, 2))
        return np.column_stack([
            ox + (cells[:, 1] + jitter[:, 0]) * res,
            oy + (cells[:, 0] + jitter[:, 1]) * res,
            self.rng.uniform(-np.pi, np.pi, count),
        ])

    def diffuse(self, std: tuple[float, float, float]) -> None:
        """Scatter every particle by Gaussian noise (std in m, m, rad): a motion not believed."""
        n = len(self.particles)
        self.particles = self.particles + self.rng.normal(0.0, 1.0, (n, 3)) * np.asarray(std)
        self.particles[:, 2] = _wrap(self.particles[:, 2])

    # ------------------------------------------------------------------ motion

    def predict(self, odom_from: tuple[float, float, float],
                odom_to: tuple[float, float, float]) -> None:
        """Move every particle by the odometry change, with sampled noise.

        Args:
            odom_from: Previous odometry pose (x, y, yaw) in the odom frame.
            odom_to: Current odometry pose.
        """
        x0, y0, t0 = odom_from
        x1, y1, t1 = odom_to
        trans = math.hypot(x1 - x0, y1 - y0)
        rot1 = math.atan2(y1 - y0, x1 - x0) - t0 if trans > 1e-3 else 0.0
        rot1 = float(_wrap(rot1))
        if abs(rot1) > math.pi / 2:  # driving backwards
            rot1 = float(_wrap(rot1 - math.pi))
            trans = -trans
        rot2 = float(_wrap(t1 - t0 - rot1))
        if trans == 0.0 and rot1 == 0.0 and rot2 == 0.0:
            return
        m = self.config.motion
        n = len(self.particles)
        r1, r2 = min(abs(rot1), abs(float(_wrap(rot1 - math.pi)))), min(
            abs(rot2), abs(float(_wrap(rot2 - math.pi))))
        sd_rot1 = math.sqrt(m.rot_from_rot * r1**2 + m.rot_from_trans * trans**2)
        sd_trans = math.sqrt(m.trans_from_trans * trans**2 + m.trans_from_rot * (r1**2 + r2**2))
        sd_rot2 = math.sqrt(m.rot_from_rot * r2**2 + m.rot_from_trans * trans**2)
        noise = self.rng.standard_normal((n, 3))
        h_rot1 = rot1 + sd_rot1 * noise[:, 0]
        h_trans = trans + sd_trans * noise[:, 1]
        h_rot2 = rot2 + sd_rot2 * noise[:, 2]
        p = self.particles
        heading = p[:, 2] + h_rot1
        p[:, 0] += h_trans * np.cos(heading)
        p[:, 1] += h_trans * np.sin(heading)
        p[:, 2] = _wrap(heading + h_rot2)

    # ------------------------------------------------------------------ sensing

    def log_likelihoods(self, ranges_m: NDArray[np.floating], angles_rad: NDArray[np.floating],
                        poses: NDArray[np.float64] | None = None
                        ) -> tuple[NDArray[np.float64], int]:
        """Summed beam log-likelihood per particle (or per given pose), and the beam count."""
        s = self.config.sensor
        ranges = np.asarray(ranges_m, dtype=np.float64)
        angles = np.asarray(angles_rad, dtype=np.float64)
        pick = np.linspace(0, len(ranges) - 1, min(s.beams, len(ranges))).round().astype(int)
        r, a = ranges[pick], angles[pick]
        use = np.isfinite(r) & (r < s.max_range_m)
        r, a = r[use], a[use]
        poses = self.particles if poses is None else poses
        if len(r) == 0:
            return np.zeros(len(poses)), 0
        f = self.field
        ox, oy = s.lidar_offset_m
        out = _beam_log_likelihoods(
            np.ascontiguousarray(poses), r * np.cos(a), r * np.sin(a), ox, oy,
            f.log_p, f.log_p_outside, f.rows, f.cols, f.origin[0], f.origin[1], f.inv_res,
        )
        return out, len(r)

    def unexplained(self, ranges_m: NDArray[np.floating], angles_rad: NDArray[np.floating]
                    ) -> NDArray[np.bool_]:
        """The beams that end on something the map lacks, seen from the estimate (see above)."""
        s = self.config.sensor
        ranges = np.asarray(ranges_m, dtype=np.float64)
        none = np.zeros(len(ranges), dtype=bool)
        if s.short_gate_m <= 0 or len(ranges) == 0 or not np.isfinite(self.particles).all():
            return none
        (x, y, yaw), cov = self.estimate()
        if math.sqrt(max(0.0, cov[0, 0] + cov[1, 1])) > s.short_gate_spread_m:
            return none
        ox, oy = s.lidar_offset_m
        lx = x + math.cos(yaw) * ox - math.sin(yaw) * oy
        ly = y + math.sin(yaw) * ox + math.cos(yaw) * oy
        g = self.grid
        expected = _expected_ranges(lx, ly, np.asarray(angles_rad, dtype=np.float64) + yaw,
                                    g.occupied, g.origin_xy_m[0], g.origin_xy_m[1],
                                    g.resolution_m, s.max_range_m)
        short = np.isfinite(ranges) & (ranges < expected - s.short_gate_m)
        return short if short.mean() <= s.short_gate_share else none

    def update(self, ranges_m: NDArray[np.floating], angles_rad: NDArray[np.floating]) -> None:
        """Weigh the particles by a scan, then resample if their weights have degenerated."""
        cfg = self.config
        ranges_m = np.where(self.unexplained(ranges_m, angles_rad), np.inf, ranges_m)
        loglik, beams = self.log_likelihoods(ranges_m, angles_rad)
        if beams == 0:
            return
        self.updates += 1
        # Augmented MCL: the average per-beam likelihood, on a scale that does not depend
        # on how many beams were used.
        per_beam = np.exp(loglik / beams)
        w_avg = float(np.sum(self.weights * per_beam))
        self.w_slow += cfg.alpha_slow * (w_avg - self.w_slow)
        self.w_fast += cfg.alpha_fast * (w_avg - self.w_fast)
        # A particle with a non-finite pose (a numerical accident) explains nothing.
        loglik = np.where(np.isfinite(self.particles).all(axis=1), loglik, -np.inf)
        tempered = cfg.sensor.temperature * loglik
        log_w = np.log(np.maximum(self.weights, 1e-300)) + tempered
        if not np.isfinite(log_w.max()):
            self.initialise_global()  # nothing explains the scan: start over
            return
        log_w -= log_w.max()
        w = np.exp(log_w)
        total = w.sum()
        if not (np.isfinite(total) and total > 0):
            self.initialise_global()  # nothing explains the scan: start over
            return
        self.weights = w / total
        self._scan = (ranges_m, angles_rad)
        self.resampled = False
        inject = max(0.0, 1.0 - self.w_fast / self.w_slow) if self.w_slow > 0 else 0.0
        if effective_sample_size(self.weights) < cfg.resample_ess_share * len(self.weights) or (
                inject > 0.05):
            self._resample(inject)

    def _resample(self, inject: float) -> None:
        n = len(self.particles)
        centre = self.estimate()[0] if inject > 0 else None
        keep = systematic_resample(self.weights, self.rng)
        if n > self.config.particles and self._converged(keep):
            n = self.config.particles  # a converged global cloud shrinks to the usual size
            keep = keep[np.sort(self.rng.choice(len(keep), size=n, replace=False))]
        self.particles = self.particles[keep]
        count = int(self.rng.binomial(n, min(inject, 0.5))) if inject > 0 else 0
        if count:
            slots = self.rng.choice(n, size=count, replace=False)
            # Half the new particles near the current estimate, half anywhere the scan fits:
            # a robot pushed or slipping (a bump the odometry does not see) leaves the cloud
            # a little off, and a fit that falls for that is mended near by, where look-alike
            # places elsewhere in the house would otherwise take over the estimate.
            local = count // 2
            assert centre is not None
            self.particles[slots[:local]] = self._poses_near(centre, local)
            self.particles[slots[local:]] = self._scan_guided_poses(count - local)
        self.weights = np.full(n, 1.0 / n)
        self.resampled = True

    def _poses_near(self, centre: NDArray[np.float64], count: int) -> NDArray[np.float64]:
        """Poses scattered about ``centre`` (x, y, yaw) by ``recovery_std``."""
        x, y, yaw = (float(v) for v in centre)
        std = self.config.recovery_std
        poses = np.column_stack([self.rng.normal(x, std[0], count),
                                 self.rng.normal(y, std[1], count),
                                 _wrap(self.rng.normal(yaw, std[2], count))])
        return poses

    def _scan_guided_poses(self, count: int) -> NDArray[np.float64]:
        """Random poses drawn in proportion to how well they explain the last scan."""
        candidates = self._random_poses(max(4 * count, 4000))
        loglik, beams = self.log_likelihoods(*self._scan, poses=candidates)
        if beams == 0:
            return candidates[:count]
        logw = self.config.sensor.temperature * loglik
        w = np.exp(logw - logw.max())
        pick = systematic_resample(w / w.sum(), self.rng)
        chosen = candidates[self.rng.choice(pick, size=count, replace=False)]
        return np.asarray(chosen)

    def _converged(self, keep: NDArray[np.int64]) -> bool:
        """True if the resampled particles sit in one cluster (1 m, 0.5 rad)."""
        p = self.particles[keep]
        spread = np.hypot(p[:, 0] - np.median(p[:, 0]), p[:, 1] - np.median(p[:, 1]))
        return bool(np.quantile(spread, 0.95) < 1.0)

    # ------------------------------------------------------------------ estimate

    def estimate(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Pose (x, y, yaw) and its 3x3 covariance, over the strongest particle cluster."""
        p, w = self.particles, self.weights
        bins = np.floor(p[:, :2] / 0.5).astype(np.int64)
        yaw_bin = np.floor((p[:, 2] + np.pi) / (np.pi / 4)).astype(np.int64) % 8
        keys = (bins[:, 0] * 1_000_003 + bins[:, 1]) * 8 + yaw_bin
        _, inverse = np.unique(keys, return_inverse=True)
        mass = np.bincount(inverse, weights=w)
        best = int(np.argmax(mass))
        anchor = p[inverse == best]
        ax, ay = anchor[:, 0].mean(), anchor[:, 1].mean()
        ayaw = math.atan2(np.sin(anchor[:, 2]).mean(), np.cos(anchor[:, 2]).mean())
        near = (np.hypot(p[:, 0] - ax, p[:, 1] - ay) < 0.75) & (
            np.abs(_wrap(p[:, 2] - ayaw)) < np.pi / 4)
        pw = w[near] / w[near].sum()
        sel = p[near]
        mx, my = float(pw @ sel[:, 0]), float(pw @ sel[:, 1])
        myaw = math.atan2(float(pw @ np.sin(sel[:, 2])), float(pw @ np.cos(sel[:, 2])))
        d = np.column_stack([sel[:, 0] - mx, sel[:, 1] - my, _wrap(sel[:, 2] - myaw)])
        cov = (d * pw[:, None]).T @ d
        return np.array([mx, my, myaw]), cov
