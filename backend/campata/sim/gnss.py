"""GNSS (RTK rover) error model: reported accuracies, true errors and arrival times of fixes.

Meaning of the reported accuracies (as u-blox documents hAcc/vAcc and as the paper reads hAcc):
``hacc`` is the 1-sigma *radial* horizontal error (distance RMS): the east and north errors are each
N(0, (hAcc/sqrt 2)^2), so E[e_E^2 + e_N^2] = hAcc^2; ``vacc`` is the 1-sigma vertical error.
The simulated errors are consistent with what the receiver reports, except in multipath bursts,
where the receiver lies on purpose.

Regimes (per epoch):
- RTK fixed: hAcc in 14-25 mm (uniform marginal, a Gauss-Markov process of correlation time
  :data:`HACC_TAU_S` mapped through the normal CDF, quantised to 1 mm as receivers report it);
  vAcc = hAcc x (1.4-2.0) (same construction); errors = accuracy x unit Gauss-Markov processes of
  correlation time :data:`FIXED_ERROR_TAU_S` (horizontal and vertical, independent per axis).
- Under the deck (scenario ``viaduct``): fix type float (hAcc < 1 m) or single; hAcc a Gauss-Markov
  process of correlation time :data:`DECK_HACC_TAU_S` mapped onto a Kumaraswamy distribution on
  [0.30, 8.154] m whose mean and SD are the paper's Table 3 (2.780 m, 2.057 m); errors = accuracy x
  unit Gauss-Markov processes of correlation time :data:`DECK_ERROR_TAU_S`.
- Leaving the deck: float re-convergence, hAcc decaying to 5 cm with time constant
  :data:`RECONVERGENCE_TAU_S`; RTK fixed returns 8-20 s after leaving the deck.
- Multipath bursts (scenario ``multipath``): from 40-70 s, then every 30-70 s, bursts of 5-20 s of
  fixes that still say "fixed" with hAcc 14-25 mm but carry a constant horizontal offset of
  0.5-2.0 m (uniform magnitude, uniform azimuth; vertical offset up to +/-0.5 x that).

Timing: epochs at the receiver rate on whole GNSS seconds (and fifths at 5 Hz); a fix arrives on the
device at epoch + latency (scenario: mean, jitter), in order (BLE notifications are ordered);
:data:`DROP_PROBABILITY` of fixes are lost on the link. The antenna is at the viewer (no lever arm).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from campata.sim.noise import gauss_markov, normal_cdf

HACC_FIXED_RANGE_M = (0.014, 0.025)
VACC_RATIO_RANGE = (1.4, 2.0)
HACC_TAU_S = 60.0
FIXED_ERROR_TAU_S = 60.0
DECK_HACC_RANGE_M = (0.30, 8.154)
# Kumaraswamy(a, b) shape parameters fitted so that lo + (hi - lo) X has the paper's Table 3 mean
# 2.780 m and SD 2.057 m (moments E[X^n] = b B(1 + n/a, b), Jones 2009, eq. 2.4).
DECK_KUMARASWAMY_A = 0.702531871186185
DECK_KUMARASWAMY_B = 1.4502500017156605
DECK_HACC_TAU_S = 15.0
DECK_ERROR_TAU_S = 20.0
FLOAT_BELOW_M = 1.0
RECONVERGENCE_TAU_S = 3.0
FIXED_RETURNS_AFTER_S = (8.0, 20.0)
MULTIPATH_FIRST_S = (40.0, 70.0)
MULTIPATH_GAP_S = (30.0, 70.0)
MULTIPATH_DURATION_S = (5.0, 20.0)
MULTIPATH_OFFSET_M = (0.5, 2.0)
DROP_PROBABILITY = 0.002

FIXED, DECK, RECONVERGING = 0, 1, 2


@dataclass
class GnssEpochs:
    """One row per GNSS epoch (dropped ones included, see ``delivered``)."""

    t_epoch: np.ndarray
    """(K,) device-clock time of the epoch (when the antenna was where the fix says)."""
    t_arrival: np.ndarray
    """(K,) device-clock time the fix reached the page."""
    delivered: np.ndarray
    """(K,) bool."""
    regime: np.ndarray
    fix_type: np.ndarray
    """(K,) str: fixed | float | single."""
    hacc_m: np.ndarray
    vacc_m: np.ndarray
    err_enu_m: np.ndarray
    """(K, 3) fix position minus true antenna position, including multipath offsets."""
    multipath_offset_enu_m: np.ndarray
    """(K, 3) the lie part of ``err_enu_m`` (zero outside bursts)."""
    satellites: np.ndarray
    multipath_bursts: list[tuple[float, float, float]]
    """(t_start, t_end, horizontal offset m) on the device clock."""
    fixed_returns_t: float | None
    """Epoch time RTK fixed returned after the deck (None without a deck)."""


def kumaraswamy_quantile(p: np.ndarray, a: float, b: float) -> np.ndarray:
    """Quantile of Kumaraswamy(a, b) on [0, 1]: Q(p) = (1 - (1 - p)^(1/b))^(1/a) (Kumaraswamy 1980)."""
    return (1.0 - (1.0 - np.asarray(p)) ** (1.0 / b)) ** (1.0 / a)


def deck_hacc(z: np.ndarray) -> np.ndarray:
    """Under-deck hAcc (m) from a unit Gauss-Markov process: Table 3 marginal, same correlation."""
    lo, hi = DECK_HACC_RANGE_M
    p = np.clip(normal_cdf(z), 1e-12, 1.0 - 1e-12)
    return lo + (hi - lo) * kumaraswamy_quantile(p, DECK_KUMARASWAMY_A, DECK_KUMARASWAMY_B)


def multipath_schedule(rng: np.random.Generator, t_start: float, t_end: float) -> list[tuple[float, float, float, float, float]]:
    """Bursts (t0, t1, offset_e, offset_n, offset_u) within [t_start, t_end]."""
    out = []
    t = t_start + rng.uniform(*MULTIPATH_FIRST_S)
    while t < t_end - 5.0:
        length = rng.uniform(*MULTIPATH_DURATION_S)
        mag = rng.uniform(*MULTIPATH_OFFSET_M)
        az = rng.uniform(0.0, 2 * math.pi)
        up = rng.uniform(-0.5, 0.5) * mag
        out.append((t, min(t + length, t_end), mag * math.sin(az), mag * math.cos(az), up))
        t += length + rng.uniform(*MULTIPATH_GAP_S)
    return out


def latencies(rng: np.random.Generator, k: int, mean_s: float, jitter: tuple[str, float]) -> np.ndarray:
    kind, width = jitter
    if kind == "none":
        return np.full(k, mean_s)
    if kind == "uniform":
        return mean_s + rng.uniform(-width, width, k)
    if kind == "normal":
        return np.clip(mean_s + width * rng.standard_normal(k), max(mean_s - 3 * width, 0.02), mean_s + 3 * width)
    raise ValueError(f"unknown latency jitter kind {kind!r}")


def simulate_gnss(
    rng: np.random.Generator,
    t_first_epoch: float,
    t_last_epoch: float,
    rtk_hz: int,
    deck: tuple[float, float] | None = None,
    multipath: bool = False,
    latency_s: float = 0.18,
    latency_jitter: tuple[str, float] = ("uniform", 0.01),
) -> GnssEpochs:
    """Epochs from ``t_first_epoch`` to ``t_last_epoch`` (device clock) at ``rtk_hz``."""
    dt = 1.0 / rtk_hz
    k = int(math.floor((t_last_epoch - t_first_epoch) / dt)) + 1
    t_ep = t_first_epoch + dt * np.arange(k)

    regime = np.full(k, FIXED)
    fixed_returns = None
    if deck is not None:
        d0, d1 = deck
        regime[(t_ep >= d0) & (t_ep < d1)] = DECK
        fixed_returns = d1 + rng.uniform(*FIXED_RETURNS_AFTER_S)
        regime[(t_ep >= d1) & (t_ep < fixed_returns)] = RECONVERGING
        after = t_ep[t_ep >= fixed_returns]
        fixed_returns = float(after[0]) if len(after) else None

    # RTK-fixed accuracies and unit error processes.
    lo, hi = HACC_FIXED_RANGE_M
    hacc_fixed = np.round(lo + (hi - lo) * normal_cdf(gauss_markov(rng, k, dt, HACC_TAU_S, 1.0)), 3)
    vratio = VACC_RATIO_RANGE[0] + (VACC_RATIO_RANGE[1] - VACC_RATIO_RANGE[0]) * normal_cdf(
        gauss_markov(rng, k, dt, HACC_TAU_S, 1.0)
    )
    z_fixed = np.column_stack([gauss_markov(rng, k, dt, FIXED_ERROR_TAU_S, 1.0) for _ in range(3)])
    z_deck = np.column_stack([gauss_markov(rng, k, dt, DECK_ERROR_TAU_S, 1.0) for _ in range(3)])
    h_deck = deck_hacc(gauss_markov(rng, k, dt, DECK_HACC_TAU_S, 1.0))

    hacc = hacc_fixed.copy()
    hacc[regime == DECK] = np.round(h_deck[regime == DECK], 3)
    recon = np.flatnonzero(regime == RECONVERGING)
    if len(recon):
        h_exit = hacc[recon[0] - 1] if recon[0] > 0 else 1.0
        age = t_ep[recon] - t_ep[recon[0]]
        hacc[recon] = np.round(0.05 + (h_exit - 0.05) * np.exp(-age / RECONVERGENCE_TAU_S), 3)
    vacc = np.round(hacc * vratio, 3)

    z = np.where((regime == FIXED)[:, None], z_fixed, z_deck)
    err = np.column_stack([hacc / math.sqrt(2.0) * z[:, 0], hacc / math.sqrt(2.0) * z[:, 1], vacc * z[:, 2]])

    fix_type = np.where(regime == FIXED, "fixed", np.where(hacc < FLOAT_BELOW_M, "float", "single"))

    offset = np.zeros((k, 3))
    bursts_out: list[tuple[float, float, float]] = []
    if multipath:
        for b0, b1, oe, on, ou in multipath_schedule(rng, t_first_epoch, t_last_epoch):
            sel = (t_ep >= b0) & (t_ep < b1) & (regime == FIXED)
            offset[sel] = (oe, on, ou)
            bursts_out.append((b0, b1, math.hypot(oe, on)))
    err = err + offset

    sats = np.where(regime == FIXED, 26, np.clip(np.round(14 - 1.2 * hacc), 5, 14)).astype(int)
    sats = sats + rng.integers(-3, 4, k)

    lat_s = latencies(rng, k, latency_s, latency_jitter)
    t_arr = t_ep + lat_s
    for i in range(1, k):  # in order, at least 1 ms apart
        if t_arr[i] < t_arr[i - 1] + 0.001:
            t_arr[i] = t_arr[i - 1] + 0.001
    delivered = rng.uniform(size=k) >= DROP_PROBABILITY

    return GnssEpochs(
        t_epoch=t_ep, t_arrival=t_arr, delivered=delivered, regime=regime, fix_type=fix_type,
        hacc_m=hacc, vacc_m=vacc, err_enu_m=err, multipath_offset_enu_m=offset, satellites=sats,
        multipath_bursts=bursts_out, fixed_returns_t=fixed_returns,
    )
