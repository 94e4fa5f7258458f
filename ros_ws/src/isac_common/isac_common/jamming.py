"""A friendly jammer UAV's noise in the paper's link model (issue 28).

The jammer flies at its own altitude H_j, at j[n], and sends Gaussian noise of power p_j. It
reaches a ground node at g through the paper's free-space path loss, as the ISAC UAV's signal does
(eqs. (5)-(6) with H_j for H):

    I_g = p_j rho_0 / (H_j^2 + ||j - g||^2),

and counts as noise there: Bob's and Eve's SINRs are

    SINR_b = p_0 h_b / (sigma^2 + I_b),    SINR_w = p_0 h_w / (sigma_e^2 + I_w),

R = B log2(1 + SINR) each, and the secrecy rate [R_b - R_w]^+ as eq. (9). Bob cannot cancel the
noise (he does not know the sequence); with ``jammer.bob_cancels: 1`` he does (the literature's
upper case) and I_b is 0. Noise of power sigma^2 + I is the paper's model with another noise power:
:func:`jammed_system` turns the jamming of one slot into that system, so that the paper's rates and
its planner apply unchanged for a given jammer position and power. No rclpy.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from . import model
from .params import JammerParams, SystemParams, dbm_to_watt, watt_to_dbm


def jamming_w(system: SystemParams, jammer: JammerParams, jammer_xy: Any, ground_xy: Any, power_w: Any) -> np.ndarray:
    """I_g = p_j rho_0 / (H_j^2 + ||j - g||^2): the jammer's noise power at a ground node, in W."""
    return np.asarray(power_w, dtype=float) * model.channel_gain(jammer_xy, ground_xy, jammer.altitude_m, system.rho0)


def jammed_system(
    system: SystemParams, jammer: JammerParams, jammer_xy: Any, power_w: float, bob_xy: Any, eve_xy: Any
) -> SystemParams:
    """The paper's system with the slot's jamming added to the noise at Bob (unless he cancels it)
    and at Eve: its rates are the SINR rates, its planner plans against this jamming."""
    at_bob = 0.0 if jammer.bob_cancels else float(jamming_w(system, jammer, jammer_xy, bob_xy, power_w))
    at_eve = float(jamming_w(system, jammer, jammer_xy, eve_xy, power_w))
    return dataclasses.replace(
        system,
        noise_bob_dbm=float(watt_to_dbm(system.noise_bob_w + at_bob)),
        noise_eve_dbm=float(watt_to_dbm(system.noise_eve_w + at_eve)),
    )


def link_rates_bps(
    system: SystemParams,
    jammer: JammerParams,
    uav_xy: Any,
    bob_xy: Any,
    eve_xy: Any,
    jammer_xy: Any,
    power_w: Any,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(R_b, R_w, [R_s]^+) with the jammer's noise in both SINRs (any leading axes broadcast)."""
    at_bob = 0.0 if jammer.bob_cancels else jamming_w(system, jammer, jammer_xy, bob_xy, power_w)
    at_eve = jamming_w(system, jammer, jammer_xy, eve_xy, power_w)
    rate_bob = model.rate_bps(
        model.channel_gain(uav_xy, bob_xy, system.altitude_m, system.rho0),
        system.tx_power_w,
        system.noise_bob_w + at_bob,
        system.bandwidth_hz,
    )
    rate_eve = model.rate_bps(
        model.channel_gain(uav_xy, eve_xy, system.altitude_m, system.rho0),
        system.tx_power_w,
        system.noise_eve_w + at_eve,
        system.bandwidth_hz,
    )
    return rate_bob, rate_eve, model.secrecy_rate_bps(rate_bob, rate_eve)


def weighted_objective_bps(
    system: SystemParams,
    jammer: JammerParams,
    alpha: float,
    uav_xy: Any,
    bob_xy: Any,
    eve_xy: Any,
    jammer_xy: Any,
    power_w: Any,
) -> np.ndarray:
    """Problem (17)'s objective with the jamming: alpha R_b - (1 - alpha) R_w."""
    rate_bob, rate_eve, _ = link_rates_bps(system, jammer, uav_xy, bob_xy, eve_xy, jammer_xy, power_w)
    return alpha * rate_bob - (1.0 - alpha) * rate_eve


def at_radar_w(system: SystemParams, jammer: JammerParams, uav_xy: Any, jammer_xy: Any, power_w: float) -> float:
    """The jammer's noise at the ISAC UAV's own radar receiver, in W: the same path loss over the
    UAVs' distance, (H_j - H)^2 + ||j - q||^2, no nearer than the path loss's 1 m reference (rho_0
    is the gain at 1 m). Its noise is white over the band, so it adds to the receiver's."""
    gap = np.asarray(jammer_xy, dtype=float) - np.asarray(uav_xy, dtype=float)
    distance_sq = (jammer.altitude_m - system.altitude_m) ** 2 + float(np.sum(gap * gap))
    return float(power_w) * system.rho0 / max(distance_sq, 1.0)


def max_power_w(jammer: JammerParams) -> float:
    """p_max, in W."""
    return float(dbm_to_watt(jammer.power_dbm))
