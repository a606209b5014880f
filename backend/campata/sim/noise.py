"""Random processes the field simulator is built from: first-order Gauss-Markov processes (in time or
in travelled distance), their smoothed second-order form, and the Gaussian CDF used to map a
unit Gauss-Markov process onto any marginal distribution.

Pure functions of a ``numpy.random.Generator``: the same generator state gives the same samples.

>>> import numpy as np
>>> x = gauss_markov(np.random.default_rng(1), 200_000, dt_s=1.0, tau_s=10.0, sigma=2.0)
>>> round(float(x.std()), 1)
2.0
"""

from __future__ import annotations

import math

import numpy as np


def gauss_markov(
    rng: np.random.Generator, n: int, dt_s: float, tau_s: float, sigma: float, x0: float | None = None
) -> np.ndarray:
    """``n`` samples of a stationary first-order Gauss-Markov process (discrete Ornstein-Uhlenbeck).

    x[k+1] = phi x[k] + sigma sqrt(1 - phi^2) w[k], phi = exp(-dt/tau), w ~ N(0, 1)
    (Brown & Hwang, *Introduction to Random Signals and Applied Kalman Filtering*, 4th ed., eq. 4.2.26),
    so that the autocorrelation is sigma^2 exp(-|lag|/tau) exactly at every sample spacing. The first
    sample is drawn from the stationary distribution unless ``x0`` is given.
    """
    if n <= 0:
        return np.zeros(0)
    phi = math.exp(-dt_s / tau_s)
    q = sigma * math.sqrt(1.0 - phi * phi)
    w = rng.standard_normal(n)
    out = np.empty(n)
    out[0] = sigma * w[0] if x0 is None else x0
    for k in range(1, n):
        out[k] = phi * out[k - 1] + q * w[k]
    return out


def gauss_markov_irregular(
    rng: np.random.Generator, steps: np.ndarray, tau: float, sigma: float
) -> np.ndarray:
    """A first-order Gauss-Markov process sampled after the (non-negative) increments ``steps`` of
    its index variable (time or travelled distance); ``len(steps) + 1`` samples.

    Same exact discretisation as :func:`gauss_markov`, with phi_k = exp(-steps[k] / tau).
    """
    steps = np.asarray(steps, dtype=float)
    phi = np.exp(-steps / tau)
    q = sigma * np.sqrt(1.0 - phi * phi)
    w = rng.standard_normal(len(steps) + 1)
    out = np.empty(len(steps) + 1)
    out[0] = sigma * w[0]
    for k in range(len(steps)):
        out[k + 1] = phi[k] * out[k] + q[k] * w[k + 1]
    return out


def smooth_gauss_markov(
    rng: np.random.Generator, n: int, dt_s: float, tau_s: float, sigma: float, smoothing_s: float
) -> np.ndarray:
    """A Gauss-Markov process passed through a first-order low-pass of time constant ``smoothing_s``
    and rescaled to standard deviation ``sigma``: a differentiable path (finite velocity), as body
    and hand motion are, with correlation time about ``tau_s``.
    """
    raw = gauss_markov(rng, n, dt_s, tau_s, 1.0)
    a = 1.0 - math.exp(-dt_s / smoothing_s)
    out = np.empty(n)
    acc = raw[0]
    for k in range(n):
        acc += a * (raw[k] - acc)
        out[k] = acc
    # Stationary variance of a first-order low-pass (time constant s) driven by a unit OU process of
    # correlation time tau: tau / (tau + s) (continuous-time limit).
    return out * (sigma / math.sqrt(tau_s / (tau_s + smoothing_s)))


def normal_cdf(x: np.ndarray) -> np.ndarray:
    """Standard normal cumulative distribution Phi(x) = (1 + erf(x / sqrt 2)) / 2, element-wise."""
    x = np.asarray(x, dtype=float)
    return 0.5 * (1.0 + _erf(x / math.sqrt(2.0)))


_erf = np.vectorize(math.erf, otypes=[float])
