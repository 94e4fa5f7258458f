"""Eve tracked from her own echoes (``eve.source: tracked``): a particle filter. Core code, numpy only.

Eve is a passive ground node, but she reflects the UAV's signal. One radar on one UAV measures
her range (and, from the Doppler, her range rate), never her bearing: a single range puts her on a
ring around the UAV, which no Gaussian describes. A particle filter holds the ring as it is, and
the UAV's own motion, seeing her from other points, shrinks it to her position; an optional prior
region (``eve.prior_*``) starts it near her instead of anywhere in the area.

Each slot: the particles move at constant velocity with the model's noise, then are weighted by
the likelihood of the slot's echoes that were not taken as Bob's, against clutter and a missed
detection: p(Z | x) is proportional to (1 - P_D) + (P_D / lambda) sum_i N(z_i; h(x), R), so no
echo has to be named hers. The estimate is the particles' weighted mean and covariance; it is
*usable* while its position std (largest axis) is at most ``eve.max_position_std_m``. A track
whose cloud explains none of the slot's echoes for ``eve.lost_slots`` slots in a row (its
predicted density of her echo at each below the clutter's) has lost her: it is dropped, reported,
and started again from the prior, or without one from the next echoes' rings. (A track was once
dropped when its std grew past the bound; but a track grows wide by itself where the UAV's path
tells little of her, ranges alone from a UAV hovering over Bob, and dropping it threw away all it
knew: with that rule the error at slot 299 was 7-38 m on 6 seeds, without it 1-18 m but one.)

Deterministic for its seed (``eve.particle_seed``): the graph's tracker node and the batch loop
draw the same numbers in the same order.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from isac_common import model
from isac_common.eve_cloud import CLOUD_POINTS, EveCloud
from isac_common.params import EveParams, SystemParams, TrackerParams

from .ekf import PoseVelocity
from .state import Belief, transition_matrix


@dataclass
class EveOutcome:
    """Eve's track after slot n: x[n], x[n+1|n], whether the planner may use it, and what happened."""

    filtered: Belief
    predicted: Belief
    usable: bool
    dropped: bool  # the track lost her in this slot and was started again
    echoes_used: int
    cloud: EveCloud  # x_i[n+1|n] as CLOUD_POINTS equally weighted particles: the planner's search for her


@dataclass
class EveCounters:
    """On /diagnostics as eve_*: ``restarts`` counts every start of the track, the first included."""

    slots: int = 0
    usable_slots: int = 0
    dropped: int = 0
    restarts: int = 0
    no_echoes: int = 0

    def as_dict(self) -> dict[str, int]:
        return {f'eve_{k}': v for k, v in self.__dict__.items()}


# Of a track started from the first echoes (no prior), the share of particles spread over the area
# rather than on the echoes' rings: her echo may be missing from the slot (1 - P_D = 0.1 by default),
# and the background is what lets the track find her later then.
RING_BACKGROUND_SHARE = 0.2


class EveTracker:
    def __init__(self, system: SystemParams, tracker: TrackerParams, params: EveParams) -> None:
        self.system, self.params = system, params
        self.rng = np.random.default_rng(params.particle_seed)
        self.phi = transition_matrix(system.slot_s)
        self.q = np.diag([params.position_noise_std_m**2, params.velocity_noise_std_mps**2] * 2)
        self.range_variance = tracker.sigma_range_m**2
        self.uses_doppler = tracker.measurement == 'range_doppler'
        self.range_rate_variance = model.range_rate_variance_m2ps2(tracker.sigma_doppler_hz, system.carrier_hz)
        self.clutter_density_per_m = tracker.clutter_density_per_m
        self.clutter_range_rate_width_mps = tracker.clutter_range_rate_width_mps
        self.counters = EveCounters()
        self.pose_velocity = PoseVelocity(system.slot_s)
        self.unexplained_slots = 0  # slots in a row whose echoes the track does not explain
        self._initialise()

    def _initialise(self) -> None:
        p, n = self.params, self.params.particles
        area = np.array([self.system.area_x_m, self.system.area_y_m])
        if p.prior_std_m > 0:
            xy = np.array([p.prior_x_m, p.prior_y_m]) + p.prior_std_m * self.rng.standard_normal((n, 2))
        else:
            xy = self.rng.uniform(0.0, 1.0, (n, 2)) * area
        velocity = p.init_velocity_std_mps * self.rng.standard_normal((n, 2))
        self.particles = np.empty((n, 4))
        self.particles[:, list(model.POSITION_INDICES)] = np.clip(xy, 0.0, area)
        self.particles[:, list(model.VELOCITY_INDICES)] = velocity
        self.log_weights = np.full(n, -math.log(n))
        self.counters.restarts += 1
        self.unexplained_slots = 0
        # Without a prior, the first slot with echoes draws the particles again, on their rings.
        self.awaiting_echoes = p.prior_std_m <= 0

    def _draw_from_rings(self, uav_xy: np.ndarray, ranges_m: np.ndarray) -> None:
        """A track without a prior starts where the first echoes put her: on their rings.

        Spread uniformly over the area, the particles would put about 13 of 2000 within a few sigma_d of
        a 180 m ring (the area is 1 km^2), and the first resampling would leave the ring held by those
        few points, 80 m apart: the track then settled on whichever lay nearest the next rings, often
        far from her, and was confident there (measured: with 100 000 particles spread the same way the
        error at slot 299 fell from about 200 m to 2-31 m, ranges alone, 6 seeds). So the first slot's
        echoes propose the particles instead: a share RING_BACKGROUND_SHARE spread over the area (she
        may not be among the echoes), the rest on the ring of an echo picked at random (range drawn
        about its measured range with the filter's sigma_d, bearing uniform). Each particle's weight is
        the uniform prior over the proposal's density at it, so that the echoes' likelihood, weighed in
        next as for every slot, gives the filter's exact posterior: only the particles' places change,
        not what they stand for. A ring's density in the plane at slant range d is
        N(d; z, sigma_d^2) / (2 pi d) (bearing uniform; the map from range to ground distance rho has
        d rho / d d = d / rho, and the plane's area element is rho d rho d theta)."""
        n, h = self.params.particles, float(self.system.altitude_m)
        area = np.array([self.system.area_x_m, self.system.area_y_m])
        # Only ranges she could be at: from H (straight below) to the area's diagonal, with sigma_d's
        # spread; and only from a UAV over the area. Anything else (a forged echo, a forged pose)
        # leaves the track waiting for the next slot's echoes, as a slot without any does.
        sigma = math.sqrt(self.range_variance)
        farthest = math.sqrt(h * h + float(area @ area)) + 5.0 * sigma
        ranges_m = ranges_m[(ranges_m >= h - 5.0 * sigma) & (ranges_m <= farthest)]
        if not len(ranges_m) or not bool(np.all((uav_xy >= 0.0) & (uav_xy <= area))):
            return
        n_ring = n - int(round(RING_BACKGROUND_SHARE * n))
        pick = self.rng.integers(0, len(ranges_m), n_ring)
        slant = ranges_m[pick] + sigma * self.rng.standard_normal(n_ring)
        rho = np.sqrt(np.maximum(slant**2 - h**2, 0.0))
        bearing = 2.0 * math.pi * self.rng.random(n_ring)
        ring_xy = uav_xy + rho[:, None] * np.column_stack([np.cos(bearing), np.sin(bearing)])
        xy = np.vstack([ring_xy, self.rng.uniform(0.0, 1.0, (n - n_ring, 2)) * area])
        self.particles[:, list(model.POSITION_INDICES)] = xy
        self.particles[:, list(model.VELOCITY_INDICES)] = self.params.init_velocity_std_mps * self.rng.standard_normal(
            (n, 2)
        )
        d = model.slant_range_m(uav_xy, xy, h)
        ring = np.mean(
            np.exp(-0.5 * (d[:, None] - ranges_m[None, :]) ** 2 / self.range_variance)
            / (math.sqrt(2.0 * math.pi) * sigma),
            axis=1,
        ) / (2.0 * math.pi * d)
        proposal = RING_BACKGROUND_SHARE / float(area[0] * area[1]) + (1.0 - RING_BACKGROUND_SHARE) * ring
        inside = np.all((xy >= 0.0) & (xy <= area), axis=1)
        with np.errstate(divide='ignore'):
            log_weights = np.where(inside, -np.log(proposal), -np.inf)
        self.log_weights = log_weights - _logsumexp(log_weights)
        self.awaiting_echoes = False

    def _move(self) -> None:
        """Constant velocity with the model's noise; Eve stays on the ground inside the area."""
        noise = self.rng.standard_normal(self.particles.shape) * np.sqrt(np.diag(self.q))
        self.particles = self.particles @ self.phi.T + noise
        pos = list(model.POSITION_INDICES)
        self.particles[:, pos] = np.clip(self.particles[:, pos], 0.0, [self.system.area_x_m, self.system.area_y_m])

    def _weigh(self, uav_xy: np.ndarray, uav_velocity_xy: np.ndarray | None, echoes: np.ndarray) -> int:
        """Multiplies in the likelihood of the slot's echoes (K, 2: range, range rate); returns how
        many were finite measurements."""
        ranges = echoes[:, 0]
        finite = np.isfinite(ranges)
        doppler = self.uses_doppler and uav_velocity_xy is not None and np.all(np.isfinite(echoes[finite, 1]))
        z = echoes[finite]
        if len(z) == 0:
            self.counters.no_echoes += 1
            return 0
        pos = self.particles[:, list(model.POSITION_INDICES)]
        predicted_range = model.slant_range_m(uav_xy, pos, self.system.altitude_m)
        log_lik = -0.5 * (z[None, :, 0] - predicted_range[:, None]) ** 2 / self.range_variance - 0.5 * math.log(
            2.0 * math.pi * self.range_variance
        )
        density = self.clutter_density_per_m
        if doppler:
            predicted_rate = model.measurement_range_rate_mps(
                self.particles, uav_xy, uav_velocity_xy, self.system.altitude_m
            )
            log_lik += -0.5 * (
                z[None, :, 1] - predicted_rate[:, None]
            ) ** 2 / self.range_rate_variance - 0.5 * math.log(2.0 * math.pi * self.range_rate_variance)
            density /= self.clutter_range_rate_width_mps
        p_d = self.params.detection_probability
        # Her echo's predicted density at each echo, over the cloud, against the clutter's: the track
        # explains the slot where it is above the clutter's at one echo at least (an echo no particle
        # could give has log density -inf: explained by none).
        with np.errstate(divide='ignore'):
            predicted_density = _logsumexp(self.log_weights[:, None] + log_lik, axis=0)
        explained = bool(np.max(predicted_density) > math.log(density))
        self.unexplained_slots = 0 if explained else self.unexplained_slots + 1
        echo_term = math.log(p_d / density) + _logsumexp(log_lik, axis=1)
        self.log_weights += np.logaddexp(math.log(1.0 - p_d), echo_term)
        self.log_weights -= _logsumexp(self.log_weights)
        return len(z)

    def _resample_if_degenerate(self) -> None:
        weights = np.exp(self.log_weights)
        n = len(weights)
        if 1.0 / float(np.sum(weights**2)) >= 0.5 * n:
            return
        positions = (self.rng.random() + np.arange(n)) / n  # systematic resampling
        index = np.minimum(np.searchsorted(np.cumsum(weights), positions), n - 1)
        self.particles = self.particles[index]
        self.log_weights = np.full(n, -math.log(n))

    def estimate(self) -> Belief:
        weights = np.exp(self.log_weights)
        mean = weights @ self.particles
        centred = self.particles - mean
        cov = (centred.T * weights) @ centred
        return Belief(mean, 0.5 * (cov + cov.T))

    def cloud(self, points: int = CLOUD_POINTS) -> EveCloud:
        """The particles predicted to the next slot, ``points`` of them picked by systematic
        selection at a fixed offset (the filter's random draws are not touched, so a run draws the
        same numbers whether or not anyone asks), carried at their velocity without noise."""
        weights = np.exp(self.log_weights)
        positions = (0.5 + np.arange(points)) / points
        index = np.minimum(np.searchsorted(np.cumsum(weights), positions), len(weights) - 1)
        return EveCloud(
            particles=self.particles[index] @ self.phi.T,
            range_variance_m2=self.range_variance,
            range_rate_variance_m2ps2=self.range_rate_variance if self.uses_doppler else None,
            detection_probability=self.params.detection_probability,
        )

    def step(self, slot: int, uav_xy: np.ndarray | None, echoes: np.ndarray | None) -> EveOutcome:
        """Slot n: move the particles to it (from slot 1 on), weigh them by its echoes that were
        not taken as Bob's ([range, range rate] rows; None or none: a slot without her echo),
        estimate, and predict n+1."""
        uav_velocity_xy = self.pose_velocity.update(slot, uav_xy)
        self.counters.slots += 1
        if slot > 0:
            self._move()
        used = 0
        if uav_xy is not None and np.all(np.isfinite(uav_xy)) and echoes is not None and len(echoes):
            ranges = np.asarray(echoes, dtype=float)[:, 0]
            ranges = ranges[np.isfinite(ranges)]
            if self.awaiting_echoes and len(ranges):
                self._draw_from_rings(np.asarray(uav_xy, dtype=float), ranges)
            used = self._weigh(np.asarray(uav_xy, dtype=float), uav_velocity_xy, np.asarray(echoes, dtype=float))
        elif echoes is None or not len(echoes):
            self.counters.no_echoes += 1
        dropped = self.unexplained_slots >= self.params.lost_slots
        if dropped:
            self.counters.dropped += 1
            self._initialise()
        belief = self.estimate()
        usable = model.position_std_m(belief.cov) <= self.params.max_position_std_m
        if not dropped:
            self._resample_if_degenerate()
        self.counters.usable_slots += int(usable and not dropped)
        predicted = Belief(self.phi @ belief.mean, self.phi @ belief.cov @ self.phi.T + self.q)
        return EveOutcome(belief, predicted, usable and not dropped, dropped, used, self.cloud())


def _logsumexp(values: np.ndarray, axis: int | None = None) -> np.ndarray | float:
    top = np.max(values, axis=axis, keepdims=True)
    top = np.where(np.isfinite(top), top, 0.0)
    out = np.log(np.sum(np.exp(values - top), axis=axis, keepdims=True)) + top
    return np.squeeze(out, axis=axis) if axis is not None else float(out.squeeze())
