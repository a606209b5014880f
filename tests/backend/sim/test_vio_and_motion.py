"""The VIO error model and the walking motion match their stated definitions."""

from __future__ import annotations

import math

import numpy as np
import pytest

from campata.sim import simulate
from campata.sim import trajectory as tr
from campata.sim.rotations import rotation_angle_deg


def test_vio_drift_is_about_0_8_percent_of_distance_travelled():
    ratios = []
    for seed in range(1, 7):
        s = simulate("open-sky", seed)
        err = np.linalg.norm((s.vio.p_vioInEnu - s.traj.p_viewerInEnu)[-1, :2])
        ratios.append(err / s.traj.path_length_m[-1])
    assert np.mean(ratios) == pytest.approx(0.008, abs=0.0015)
    assert max(ratios) < 0.012


def test_vio_yaw_error_is_a_slow_random_walk_reset_to_zero_at_each_segment():
    s = simulate("tracking-reset", 2)
    yaw = s.vio.yaw_error_deg
    steps = np.diff(yaw)[np.diff(s.vio.segment) == 0]
    dt = 1 / 60
    assert np.std(steps) / math.sqrt(dt) == pytest.approx(0.01, rel=0.05)
    for k in s.vio.reset_indices:
        assert yaw[k] == 0.0


def test_tracking_resets_emit_a_reset_record_and_restart_the_xr_frame(session_log):
    s, recs, _ = session_log("tracking-reset", 1)
    idx = [i for i, r in enumerate(recs) if r["type"] == "reset"]
    assert len(idx) >= 3
    for i in idx:
        after = next(r for r in recs[i:] if r["type"] == "xr")
        before = [r for r in recs[:i] if r["type"] == "xr"][-30:]
        assert after["t"] == recs[i]["t"]
        # New origin on the floor below the viewer.
        p = after["position"]
        assert abs(p["x"]) < 0.01 and abs(p["z"]) < 0.01 and abs(p["y"] - tr.EYE_HEIGHT_M) < 0.15
        # Tracking was lost (emulated position, held) just before.
        assert all(r.get("emulated_position") for r in before)
        assert len({(r["position"]["x"], r["position"]["z"]) for r in before}) == 1
    assert recs[0]["events"]["resets_t"] == [recs[i]["t"] for i in idx]


def test_walking_is_about_half_a_metre_per_second_with_turns_and_natural_stops():
    s = simulate("open-sky", 3)
    t = s.traj
    moving = t.body_speed_mps > 0.2
    assert np.median(t.body_speed_mps[moving]) == pytest.approx(0.5, abs=0.07)
    # Natural stops: runs of near-zero speed after walking started.
    still = (t.body_speed_mps < 0.02) & (t.t > t.walking_start_t + 5)
    runs = np.diff(np.concatenate([[0], still.astype(int), [0]]))
    lengths = (np.flatnonzero(runs == -1) - np.flatnonzero(runs == 1)) / 60
    assert np.sum(lengths >= 1.0) >= 3
    # Turns: a route, not a line: the walking direction covers a wide range and changes smoothly.
    v = np.diff(t.p_viewerInEnu[:, :2], axis=0)
    hdg = np.degrees(np.unwrap(np.arctan2(v[:, 0], v[:, 1])[moving[1:]]))
    assert np.ptp(hdg) > 120
    d = t.p_viewerInEnu[-1, :2] - t.p_viewerInEnu[0, :2]
    assert np.linalg.norm(d) < 0.8 * t.path_length_m[-1]
    # Smooth: frame-to-frame acceleration of the device stays human (< 5 m/s^2 at 60 Hz).
    acc = np.diff(t.p_viewerInEnu, 2, axis=0) * 3600
    assert np.percentile(np.linalg.norm(acc, axis=1), 99.9) < 5.0


def test_standing_scenario_stands_still_for_three_minutes_then_walks():
    s = simulate("standing", 1)
    t = s.traj
    stand = (t.t >= 1 + 33 + 3) & (t.t < 1 + 213)
    assert np.all(t.body_speed_mps[stand] < 1e-3)
    moved = np.linalg.norm(t.p_viewerInEnu[stand, :2] - t.p_viewerInEnu[stand][0, :2], axis=1)
    assert moved.max() < 0.25  # hand sway only
    after = t.t > 1 + 230
    assert np.median(t.body_speed_mps[after]) > 0.35
    # The inspector keeps looking around while standing.
    ang = rotation_angle_deg(t.r_viewerToEnu[stand][:1] @ np.transpose(t.r_viewerToEnu[stand], (0, 2, 1)))
    assert ang.max() > 15.0


def test_antimeridian_route_produces_longitudes_on_both_sides(session_log):
    s, recs, _ = session_log("antimeridian-high-latitude", 1)
    for kind in ("truth", "fix"):
        lon = np.array([r["lon"] for r in recs if r["type"] == kind])
        assert np.all(np.abs(lon) <= 180.0)
        assert (lon > 179.99).any() and (lon < -179.99).any(), kind
        assert np.all(np.abs(lon) > 179.99)
    lat = np.array([r["lat"] for r in recs if r["type"] == "truth"])
    assert np.all(np.abs(lat - 65.7) < 0.01)


def test_viewer_basis_looks_along_the_azimuth_with_y_up():
    r = tr.viewer_basis(np.array([0.0, 90.0]))
    assert np.allclose(-r[0][:, 2], [0, 1, 0]) and np.allclose(-r[1][:, 2], [1, 0, 0], atol=1e-12)
    assert np.allclose(r[:, :, 1], [0, 0, 1])
    assert np.allclose(r[1][:, 0], [0, -1, 0], atol=1e-12)  # looking East, right is South
