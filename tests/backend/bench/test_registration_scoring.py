"""The registration benchmark's scorer and floor oracle, on hand-made cases with known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bench.registration import score
from bench.registration_oracle import estimates_to_lines, latest_fix_estimates, oracle_estimates
from bench.registration_scoring import (
    Estimates,
    ScoringInputError,
    heading_errors_deg,
    hologram_errors,
    hologram_jumps,
    load_session,
    parse_estimates,
    recovery_time_s,
    share_registered,
    smooth_transforms,
    time_to_first_registration,
    xr_to_world,
)
from campata.sim import simulate, write_session
from campata.sim.trajectory import viewer_basis


@pytest.fixture(scope="module")
def open_sky(tmp_path_factory):
    path = tmp_path_factory.mktemp("bench") / "open-sky.jsonl"
    write_session(simulate("open-sky", 9, duration_s=120), path)
    return load_session(path)


def test_a_one_degree_heading_error_moves_a_hologram_10_m_ahead_by_17_45_cm():
    p = np.zeros((1, 3))
    e3, eh = hologram_errors(p, viewer_basis(np.array([1.0])), p, viewer_basis(np.array([0.0])))
    # Chord of a 1 degree arc of radius 10 m: 2 x 10 x sin(0.5 deg) = 0.174530 m.
    assert e3[0] == pytest.approx(0.174530, abs=1e-6)
    assert eh[0] == pytest.approx(0.174530, abs=1e-6)
    assert heading_errors_deg(viewer_basis(np.array([1.0])), viewer_basis(np.array([0.0])))[0] == pytest.approx(1.0)


def test_a_position_offset_moves_the_hologram_by_the_same_amount_whatever_the_heading():
    r = viewer_basis(np.array([0.0, 37.0, 250.0]))
    p_true = np.zeros((3, 3))
    p_est = p_true + [0.03, 0.0, 0.04]
    e3, eh = hologram_errors(p_est, r, p_true, r)
    assert np.allclose(e3, 0.05) and np.allclose(eh, 0.03)


def test_heading_errors_wrap_across_north():
    e = heading_errors_deg(viewer_basis(np.array([1.0, 179.0])), viewer_basis(np.array([359.0, -179.0])))
    assert np.allclose(e, [2.0, 2.0])


def _static_case(n=10):
    r = viewer_basis(np.linspace(0, 30, n))
    p = np.column_stack([np.linspace(0, 1, n), np.zeros(n), np.full(n, 1.5)])
    r_xr = r.copy()
    p_xr = p.copy()
    return p, r, p_xr, r_xr


def test_a_constant_registration_error_is_not_a_jump_and_a_2_cm_step_is_one():
    p, r, p_xr, r_xr = _static_case()
    g_true = xr_to_world(p, r, p_xr, r_xr)  # the XR frame is the world frame here
    offset = np.tile([0.05, -0.02, 0.01], (len(p), 1))
    g_est = xr_to_world(p + offset, r, p_xr, r_xr)
    ok = np.ones(len(p), dtype=bool)
    jumps = hologram_jumps(g_true, g_est, p, r, ok)
    assert np.isnan(jumps[0]) and np.allclose(jumps[1:], 0.0, atol=1e-12)
    offset[6:] += [0.02, 0.0, 0.0]
    jumps = hologram_jumps(g_true, xr_to_world(p + offset, r, p_xr, r_xr), p, r, ok)
    assert jumps[6] == pytest.approx(0.02, abs=1e-12)
    assert np.allclose(np.delete(jumps[1:], 5), 0.0, atol=1e-12)


def test_a_yaw_step_of_the_registration_jumps_a_hologram_10_m_ahead_by_the_chord():
    p, r, p_xr, r_xr = _static_case()
    g_true = xr_to_world(p, r, p_xr, r_xr)
    r_est = r.copy()
    r_est[4:] = viewer_basis(np.linspace(0, 30, 10)[4:] + 0.1)
    jumps = hologram_jumps(g_true, xr_to_world(p, r_est, p_xr, r_xr), p, r, np.ones(10, bool))
    assert jumps[4] == pytest.approx(2 * 10 * math.sin(math.radians(0.05)), rel=1e-6)


def test_vio_frame_noise_is_not_counted_as_a_registration_jump(open_sky):
    s = open_sky
    g_true = xr_to_world(s.p_true, s.r_true, s.p_xr, s.r_xr)
    g_smooth = smooth_transforms(*g_true, s.segment, ~s.emulated)
    # A registration frozen at the start: the estimate never moves in the XR frame.
    g_est = (np.repeat(g_smooth[0][:1], len(s.t), 0), np.repeat(g_smooth[1][:1], len(s.t), 0))
    ok = np.ones(len(s.t), dtype=bool)
    raw = hologram_jumps(g_true, g_est, s.p_true, s.r_true, ok)
    smooth = hologram_jumps(g_smooth, g_est, s.p_true, s.r_true, ok)
    assert np.nanmax(raw) > 0.004  # the noise is there (0.025 deg per axis at 10 m)
    assert np.nanmax(smooth) < 0.001  # but drift per frame is tiny


def test_time_to_first_registration_and_share_registered():
    t = np.arange(10.0)
    reg = np.array([0, 0, 0, 1, 1, 0, 1, 1, 1, 1], dtype=bool)
    assert time_to_first_registration(t, reg, walking_start_t=1.0) == 2.0
    assert share_registered(reg) == pytest.approx(6 / 7)
    assert time_to_first_registration(t, np.zeros(10, bool), 0.0) is None


def test_recovery_time_counts_from_rtk_return_until_the_trailing_mean_is_within_1_5x():
    t = np.arange(0, 20, 0.01)
    err = np.where(t < 5.0, 10.0, 1.0)
    # Trailing 1 s mean (100 samples) <= 1.5 once at most 5 of them are 10: first at t = 5.94 s.
    assert recovery_time_s(t, err, level=1.0, t_return=5.0) == pytest.approx(0.94, abs=1e-9)
    assert recovery_time_s(t, np.full_like(t, 10.0), level=1.0, t_return=5.0) is None
    # Unregistered frames (NaN) anywhere before count as outside, and do not poison later windows.
    err[:300] = np.nan
    assert recovery_time_s(t, err, level=1.0, t_return=5.0) == pytest.approx(0.94, abs=1e-9)
    err[700:710] = np.nan
    # The NaN run at 7.00-7.09 s breaks the 5 s hold: recovery restarts once it has left the window.
    assert recovery_time_s(t, err, level=1.0, t_return=5.0) == pytest.approx(7.1 + 0.99 - 5.0, abs=1e-9)


def test_a_perfect_estimate_scores_zero_through_the_replay_format(open_sky):
    s = open_sky
    n = len(s.t)
    perfect = Estimates(s.t, np.ones(n, bool), s.p_true.copy(), s.r_true.copy(), ["rtk"] * n,
                        np.full(n, 0.02), np.full(n, 0.1))
    est = parse_estimates(estimates_to_lines(s, perfect), s)
    fig = score(s, est)
    assert fig["share_registered"] == 1.0
    assert fig["ttfr_s"] == pytest.approx(s.t[0] - s.events["walking_start_t"])
    assert np.max(fig["_h3"]) < 1e-4 and np.max(fig["_hd"]) < 1e-6


def test_the_true_xr_to_enu_transform_applied_to_vio_poses_never_jumps(open_sky):
    """An estimator that knows the XR frame's true placement (but, like every estimator, renders
    with the noisy VIO pose) is charged with the VIO frame noise in its errors, not in its jumps;
    one that moves its XR->ENU transform every frame (here: following the truth exactly) is
    charged with those moves."""
    s = open_sky
    n = len(s.t)
    g_r, g_t = smooth_transforms(*xr_to_world(s.p_true, s.r_true, s.p_xr, s.r_xr), s.segment, ~s.emulated)
    p_est = np.einsum("nij,nj->ni", g_r, s.p_xr) + g_t
    r_est = g_r @ s.r_xr
    fig = score(s, Estimates(s.t, np.ones(n, bool), p_est, r_est, ["rtk"] * n, np.full(n, 0.02), np.full(n, 0.1)))
    assert fig["max_jump_m"] < 1e-3
    assert 0.002 < np.percentile(fig["_h3"], 95) < 0.02  # 0.025 deg per axis at 10 m, 0.4 mm
    truth_following = Estimates(s.t, np.ones(n, bool), s.p_true, s.r_true, ["rtk"] * n, np.full(n, 0.02), np.full(n, 0.1))
    assert score(s, truth_following)["max_jump_m"] > 0.004


def test_estimates_that_do_not_match_the_xr_records_are_refused(open_sky):
    with pytest.raises(ScoringInputError, match="estimates for"):
        parse_estimates([{"t": 1.0, "mode": "uninitialized"}], open_sky)


def test_unregistered_lines_and_aligning_modes_do_not_count_as_registered(open_sky):
    s = open_sky
    lines = [{"t": float(t), "lat": None, "lon": None, "alt": None, "q": None, "mode": "uninitialized"} for t in s.t]
    lines[5] = {"t": float(s.t[5]), "lat": 40.0, "lon": 14.0, "alt": 100.0, "q": {"x": 0, "y": 0, "z": 0, "w": 1},
                "mode": "aligning"}
    est = parse_estimates(lines, s)
    assert not est.registered.any()


def test_the_floor_oracle_takes_the_window_mean_of_latency_matched_fix_errors(open_sky):
    s = open_sky
    window_m = 10.0
    est = oracle_estimates(s, window_distance_m=window_m)
    fx = s.fixes
    truth_at_epoch = np.column_stack([np.interp(fx["t_epoch"], s.t, s.p_true[:, i]) for i in range(3)])
    err = fx["p"] - truth_at_epoch
    first = int(np.argmax(est.registered))
    assert s.t[first] >= fx["t"][0] and s.t[first - 1] < fx["t"][0]
    # Distance walked between epochs, summed step by step here.
    walked = [0.0]
    for a, b in zip(truth_at_epoch[:-1], truth_at_epoch[1:]):
        walked.append(walked[-1] + math.hypot(b[0] - a[0], b[1] - a[1]))
    walked = np.array(walked)
    for k in (first, first + 500, len(s.t) // 2, len(s.t) - 1):
        arrived = np.flatnonzero(fx["t"] <= s.t[k])
        sel = [i for i in arrived if walked[i] >= np.interp(s.t[k], fx["t_epoch"], walked) - window_m]
        w = 1.0 / fx["hacc"][sel] ** 2
        expect_h = (w[:, None] * err[sel, :2]).sum(0) / w.sum()
        assert np.allclose(est.p[k, :2] - s.p_true[k, :2], expect_h, atol=1e-9)
        assert len(sel) >= 1
    assert len(sel) < len(arrived) - 30, "at the end the 10 m window has left most fixes out"
    assert np.allclose(est.r[first:], s.r_true[first:])


def test_the_floor_is_each_latest_fix_own_error_carried_with_the_true_motion(open_sky):
    s = open_sky
    est = latest_fix_estimates(s)
    fx = s.fixes
    truth_at_epoch = np.column_stack([np.interp(fx["t_epoch"], s.t, s.p_true[:, i]) for i in range(3)])
    err = fx["p"] - truth_at_epoch
    first = int(np.argmax(est.registered))
    checked = 0
    for k in range(first, len(s.t), 97):
        last = int(np.flatnonzero(fx["t"] <= s.t[k])[-1])
        if fx["fix"][last] != "fixed":
            continue
        assert np.allclose(est.p[k] - s.p_true[k], err[last], atol=1e-9)
        checked += 1
    assert checked > 50
    assert np.allclose(est.r[first:], s.r_true[first:])
    # Its p95 at 10 m is the receiver's own error: a few centimetres, and above the smoothed oracle's.
    h_floor, _ = hologram_errors(est.p[first:], est.r[first:], s.p_true[first:], s.r_true[first:])
    sm = oracle_estimates(s)
    k0 = int(np.argmax(sm.registered))
    h_smooth, _ = hologram_errors(sm.p[k0:], sm.r[k0:], s.p_true[k0:], s.r_true[k0:])
    assert 0.02 < np.percentile(h_floor, 95) < 0.12
    assert np.percentile(h_smooth, 95) < np.percentile(h_floor, 95)
