"""The GNSS error model matches its stated definitions: accuracies, error statistics, correlation
times, the paper's Table 3 under the deck, multipath lies and latencies."""

from __future__ import annotations

import datetime as dt
import math

import numpy as np
import pytest

from campata.sim import gnss
from campata.sim.session import simulate


def _acf_time_constant(x: np.ndarray, dt_s: float) -> float:
    """Lag (s) where the sample autocorrelation first falls below 1/e."""
    x = x - x.mean()
    f = np.fft.rfft(x, 2 * len(x))
    acf = np.fft.irfft(f * np.conj(f))[: len(x)]
    acf /= acf[0]
    return float(np.argmax(acf < 1 / math.e)) * dt_s


@pytest.fixture(scope="module")
def long_fixed():
    return gnss.simulate_gnss(np.random.default_rng(11), 0.0, 60_000.0, 1)


@pytest.fixture(scope="module")
def long_deck():
    return gnss.simulate_gnss(np.random.default_rng(12), 0.0, 60_000.0, 1, deck=(-1.0, 1e9))


def test_rtk_fixed_reports_hacc_14_to_25_mm_and_vacc_1_4_to_2_times_that(long_fixed):
    g = long_fixed
    assert g.hacc_m.min() == pytest.approx(0.014) and g.hacc_m.max() == pytest.approx(0.025)
    ratio = g.vacc_m / g.hacc_m
    assert ratio.min() >= 1.4 - 0.04 and ratio.max() <= 2.0 + 0.04  # 1 mm rounding
    assert set(g.fix_type) == {"fixed"}


def test_rtk_fixed_errors_match_hacc_read_as_one_sigma_radial_and_vacc_as_one_sigma(long_fixed):
    g = long_fixed
    radial = np.sqrt(np.mean((g.err_enu_m[:, 0] ** 2 + g.err_enu_m[:, 1] ** 2) / g.hacc_m**2))
    vertical = np.sqrt(np.mean(g.err_enu_m[:, 2] ** 2 / g.vacc_m**2))
    # 60 000 samples, 60 s correlation: about 500 independent ones, SE of an RMS about 3 %.
    assert radial == pytest.approx(1.0, abs=0.1)
    assert vertical == pytest.approx(1.0, abs=0.1)
    east = np.sqrt(np.mean(g.err_enu_m[:, 0] ** 2 / g.hacc_m**2))
    assert east == pytest.approx(1 / math.sqrt(2), abs=0.08)


def test_rtk_fixed_errors_have_the_stated_correlation_time(long_fixed):
    g = long_fixed
    tau = _acf_time_constant(g.err_enu_m[:, 0] / g.hacc_m, 1.0)
    assert tau == pytest.approx(gnss.FIXED_ERROR_TAU_S, rel=0.2)
    assert _acf_time_constant(g.err_enu_m[:, 2] / g.vacc_m, 1.0) == pytest.approx(gnss.FIXED_ERROR_TAU_S, rel=0.2)


def test_under_the_deck_hacc_has_the_papers_table_3_statistics(long_deck):
    """Table 3: mean 2780 mm, SD 2057 mm, max 8154 mm (min 14 mm is an RTK-fixed sample)."""
    h = long_deck.hacc_m
    assert h.mean() == pytest.approx(2.780, rel=0.05)
    assert h.std() == pytest.approx(2.057, rel=0.06)
    assert h.min() >= 0.30 and h.max() <= 8.154
    assert h.max() > 7.5 and h.min() < 0.35
    assert _acf_time_constant(h, 1.0) == pytest.approx(gnss.DECK_HACC_TAU_S, rel=0.35)


def test_the_deck_hacc_distribution_moments_are_table_3_by_quadrature():
    """Independent check of the fitted Kumaraswamy parameters: integrate the quantile function."""
    p = (np.arange(2_000_000) + 0.5) / 2_000_000
    lo, hi = gnss.DECK_HACC_RANGE_M
    x = lo + (hi - lo) * gnss.kumaraswamy_quantile(p, gnss.DECK_KUMARASWAMY_A, gnss.DECK_KUMARASWAMY_B)
    assert x.mean() == pytest.approx(2.780, abs=0.002)
    assert x.std() == pytest.approx(2.057, abs=0.002)


def test_under_the_deck_fixes_are_float_below_1_m_and_single_above_with_consistent_errors(long_deck):
    g = long_deck
    assert set(g.fix_type[g.hacc_m < 1.0]) == {"float"}
    assert set(g.fix_type[g.hacc_m >= 1.0]) == {"single"}
    radial = np.sqrt(np.mean((g.err_enu_m[:, 0] ** 2 + g.err_enu_m[:, 1] ** 2) / g.hacc_m**2))
    assert radial == pytest.approx(1.0, abs=0.1)
    tau = _acf_time_constant(g.err_enu_m[:, 1] / g.hacc_m, 1.0)
    assert tau == pytest.approx(gnss.DECK_ERROR_TAU_S, rel=0.25)


def test_the_viaduct_session_spends_over_90_s_under_the_deck_then_returns_to_rtk_fixed():
    s = simulate("viaduct", 5)
    d0, d1 = s.deck
    assert d1 - d0 >= 90.0
    g = s.gnss
    under = (g.t_epoch >= d0) & (g.t_epoch < d1)
    assert set(g.fix_type[under]) <= {"float", "single"} and "single" in set(g.fix_type[under])
    assert g.hacc_m[under].min() >= 0.3 and g.hacc_m[under].max() <= 8.154
    before = g.t_epoch < d0
    assert set(g.fix_type[before]) == {"fixed"}
    assert g.fixed_returns_t is not None and d1 + 8.0 <= g.fixed_returns_t <= d1 + 21.0
    after = g.t_epoch >= g.fixed_returns_t
    assert set(g.fix_type[after]) == {"fixed"} and g.hacc_m[after].max() <= 0.025
    reconverging = (g.t_epoch >= d1) & (g.t_epoch < g.fixed_returns_t)
    assert set(g.fix_type[reconverging]) <= {"float", "single"}
    assert s.meta["events"]["under_deck"] == [pytest.approx(d0), pytest.approx(d1)]


def _fix_errors_from_log(recs):
    """Horizontal error of each fix against the truth at its epoch, from the log alone."""
    from campata.sim.geodesy import EnuFrame

    meta = recs[0]
    n = meta["geoid_undulation_m"]
    truth = [r for r in recs if r["type"] == "truth"]
    fixes = [r for r in recs if r["type"] == "fix"]
    t = np.array([r["t"] for r in truth])
    frame = EnuFrame(truth[0]["lat"], truth[0]["lon"], truth[0]["alt"] + n)
    pt = frame.to_enu(np.array([r["lat"] for r in truth]), np.array([r["lon"] for r in truth]),
                      np.array([r["alt"] for r in truth]) + n)
    g0 = dt.datetime.fromisoformat(meta["clock"]["gnss_epoch0"].replace("Z", "+00:00"))
    t_ep = np.array([meta["clock"]["t_epoch0"] + (dt.datetime.fromisoformat(r["gnss_time"].replace("Z", "+00:00")) - g0).total_seconds()
                     for r in fixes])
    pf = frame.to_enu(np.array([r["lat"] for r in fixes]), np.array([r["lon"] for r in fixes]),
                      np.array([r["alt"] for r in fixes]) + n)
    ptrue = np.column_stack([np.interp(t_ep, t, pt[:, i]) for i in range(3)])
    return fixes, t_ep, pf - ptrue


def test_multipath_fixes_claim_rtk_accuracy_but_are_off_by_half_a_metre_to_two(session_log):
    s, recs, _ = session_log("multipath", 2)
    fixes, t_ep, err = _fix_errors_from_log(recs)
    bursts = recs[0]["events"]["multipath_bursts"]
    assert len(bursts) >= 3
    in_burst = np.zeros(len(fixes), dtype=bool)
    for b0, b1, mag in bursts:
        in_burst |= (t_ep >= b0) & (t_ep < b1)
        assert 0.5 <= mag <= 2.0
    eh = np.hypot(err[:, 0], err[:, 1])
    assert in_burst.sum() >= 15
    # Offsets of 0.5-2 m plus the receiver's own few-cm error (5 sigma of 25 mm / sqrt 2 per axis).
    assert eh[in_burst].min() >= 0.5 - 0.1 and eh[in_burst].max() <= 2.0 + 0.1
    assert eh[~in_burst].max() < 0.12
    hacc = np.array([r["hacc"] for r in fixes])
    assert hacc.max() <= 0.025
    assert {r["fix"] for r in fixes} == {"fixed"}


@pytest.mark.parametrize("name,mean_s,sd_s", [("latency-0.18", 0.18, 0.0), ("open-sky", 0.18, 0.01 / math.sqrt(3)),
                                               ("latency-0.5-jitter", 0.5, 0.05)])
def test_fixes_arrive_in_order_at_epoch_plus_latency(session_log, name, mean_s, sd_s):
    s, recs, _ = session_log(name, 1)
    fixes, t_ep, _ = _fix_errors_from_log(recs)
    t_arr = np.array([r["t"] for r in fixes])
    lat = t_arr - t_ep
    assert np.all(np.diff(t_arr) > 0)
    assert lat.mean() == pytest.approx(mean_s, abs=max(0.15 * sd_s, 2e-6) + 0.006 * (sd_s > 0.02))
    if sd_s == 0:
        assert np.allclose(lat, mean_s, atol=2e-6)
    else:
        assert lat.std() == pytest.approx(sd_s, rel=0.25)


def test_the_5_hz_receiver_gives_epochs_every_200_ms(session_log):
    s, recs, _ = session_log("open-sky-5hz", 1)
    _, t_ep, _ = _fix_errors_from_log(recs)
    steps = np.diff(t_ep)
    assert np.median(steps) == pytest.approx(0.2, abs=1e-6)
    assert len(t_ep) > 0.99 * 5 * 358


def test_single_rtk_fixes_reproduce_the_receiver_floor_stated_in_the_issue(long_fixed):
    """hAcc 14-25 mm as 1-sigma radial and vAcc 1.4-2x: about 7.5 cm p95 3D and 4 cm horizontal
    per fix (the issue's own estimate of the floor, before any averaging)."""
    e = long_fixed.err_enu_m
    p95_3d = np.percentile(np.linalg.norm(e, axis=1), 95)
    p95_h = np.percentile(np.hypot(e[:, 0], e[:, 1]), 95)
    assert 0.06 <= p95_3d <= 0.085
    assert 0.03 <= p95_h <= 0.045


def test_a_viaduct_session_with_4289_samples_under_the_deck_reproduces_table_3():
    """The paper's sample count: 4,289 under-deck epochs at 1 Hz (the session is otherwise the
    usual viaduct walk). With a 15 s correlation, N_eff = N (1 - phi) / (1 + phi), phi = e^(-1/15),
    about 143: the mean must lie within 2.5 standard errors of 2.780 m."""
    s = simulate("viaduct", 1, duration_s=120 + 4289 + 150)
    g = s.gnss
    d0, d1 = s.deck
    h = g.hacc_m[(g.t_epoch >= d0) & (g.t_epoch < d1)]
    assert len(h) == 4289
    phi = math.exp(-1 / gnss.DECK_HACC_TAU_S)
    n_eff = len(h) * (1 - phi) / (1 + phi)
    assert abs(h.mean() - 2.780) <= 2.5 * 2.057 / math.sqrt(n_eff)
    assert h.std() == pytest.approx(2.057, rel=0.2)
    assert h.min() >= 0.30 and 7.0 < h.max() <= 8.154
