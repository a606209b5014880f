"""The floors of the registration benchmark: oracles that know the true heading and see only the
fixes' own errors.

The *floor* (:func:`latest_fix_estimates`), as the issue states it ("an estimator that knows the true
heading still shows about 7.5 cm p95 (3D) and 4 cm (horizontal) for a point 10 m ahead"): the true
orientation, and the position of the latest usable fix that has arrived, carried to each frame with
the true motion since its epoch, so the hologram error is that fix's own error. The targets are
judged against it.

The *smoothed floor* (:func:`oracle_estimates`) is stricter: it also averages the fixes' errors over
a window walked with perfectly known motion, which no estimator can do with a VIO that drifts by
0.8 % of the distance walked; it shows how much a perfect track would still gain.

Definition of the smoothed floor (per XR frame at time t):
- orientation: the true viewer orientation (so heading error 0; the hologram error is then the
  position error);
- the window: the fixes that have *arrived* by t, bounded like the ``campata`` estimator's window
  (its defaults in frontend/src/registration/campata/manager.ts): at most
  :data:`WINDOW_DISTANCE_M` walked since the fix's epoch (true horizontal path sampled at the
  epochs, so hand sway does not count), at most :data:`WINDOW_MAX_FIXES` fixes, at most
  :data:`WINDOW_MAX_AGE_S` old;
- position, while usable fixes are in the window: true position(t) + the weighted mean of the
  position errors of the usable fixes in the window; each fix's error is taken against the true
  position at its epoch (latency matched exactly). Weights 1/hAcc^2 horizontally and 1/vAcc^2
  vertically. Usable: fix type "fixed" with a finite hAcc and an error not above 5 x hAcc (a
  wrongly fixed solution is recognised with certainty: the best any estimator could do with a VIO
  consistency check);
- position, with no usable fix in the window (under the deck): dead reckoning from the last
  oracle position with the VIO displacement rotated into ENU by the true XR->ENU rotation (so only
  the VIO's translational drift adds up);
- registered from the first usable fix's arrival; mode "rtk" with fixes in the window, else
  "vio-only".
"""

from __future__ import annotations

import numpy as np

from bench.registration_scoring import Estimates, Session, smooth_transforms, xr_to_world

WINDOW_DISTANCE_M = 60.0
WINDOW_MAX_FIXES = 300
WINDOW_MAX_AGE_S = 600.0
LIE_FACTOR = 5.0


def oracle_estimates(
    session: Session,
    window_distance_m: float = WINDOW_DISTANCE_M,
    window_max_fixes: int = WINDOW_MAX_FIXES,
    window_max_age_s: float = WINDOW_MAX_AGE_S,
) -> Estimates:
    n = len(session.t)
    fx = session.fixes
    p = np.full((n, 3), np.nan)
    r = np.full((n, 3, 3), np.nan)
    modes = ["uninitialized"] * n
    if not fx:
        return Estimates(session.t, np.zeros(n, bool), p, r, modes, np.full(n, np.nan), np.full(n, np.nan))

    truth_at_epoch = np.column_stack([np.interp(fx["t_epoch"], session.t, session.p_true[:, i]) for i in range(3)])
    err = fx["p"] - truth_at_epoch
    hacc, vacc = fx["hacc"], fx["vacc"]
    usable = (fx["fix"] == "fixed") & np.isfinite(hacc) & (hacc > 0) & np.all(np.isfinite(err), axis=1)
    usable &= np.hypot(err[:, 0], err[:, 1]) <= LIE_FACTOR * np.where(np.isfinite(hacc), hacc, 0.0)
    vacc_ok = np.where(np.isfinite(vacc) & (vacc > 0), vacc, 2.0 * np.where(np.isfinite(hacc), hacc, 1.0))
    wh = np.where(usable, 1.0 / np.where(usable, hacc, 1.0) ** 2, 0.0)
    wv = np.where(usable, 1.0 / vacc_ok**2, 0.0)
    ch = np.concatenate([[0.0], np.cumsum(wh)])
    cv = np.concatenate([[0.0], np.cumsum(wv)])
    ce = np.vstack([np.zeros(2), np.cumsum(wh[:, None] * err[:, :2], axis=0)])
    cu = np.concatenate([[0.0], np.cumsum(wv * err[:, 2])])

    # Horizontal distance walked, from the true positions at the epochs (and at each frame).
    walked_fix = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(truth_at_epoch[:, :2], axis=0).T))])
    walked_now = np.interp(session.t, fx["t_epoch"], walked_fix)
    i1 = np.searchsorted(fx["t"], session.t, side="right")
    i0 = np.maximum.reduce([
        np.searchsorted(fx["t_epoch"], session.t - window_max_age_s, side="left"),
        i1 - window_max_fixes,
        np.searchsorted(walked_fix, walked_now - window_distance_m, side="left"),
    ])
    i0 = np.clip(i0, 0, i1)
    sw_h = ch[i1] - ch[i0]
    sw_v = cv[i1] - cv[i0]
    have = sw_h > 0
    mean_e = np.zeros((n, 3))
    mean_e[have, :2] = (ce[i1[have]] - ce[i0[have]]) / sw_h[have, None]
    hv = have & (sw_v > 0)
    mean_e[hv, 2] = (cu[i1[hv]] - cu[i0[hv]]) / sw_v[hv]

    g_r, g_t = xr_to_world(session.p_true, session.r_true, session.p_xr, session.r_xr)
    g_r, _ = smooth_transforms(g_r, g_t, session.segment, ~session.emulated)

    registered = np.zeros(n, dtype=bool)
    started = False
    for k in range(n):
        if have[k]:
            p[k] = session.p_true[k] + mean_e[k]
            started = True
            modes[k] = "rtk"
        elif started:
            same = session.segment[k] == session.segment[k - 1] and not (session.emulated[k] or session.emulated[k - 1])
            if same:
                p[k] = p[k - 1] + g_r[k] @ (session.p_xr[k] - session.p_xr[k - 1])
            else:
                p[k] = p[k - 1] + (session.p_true[k] - session.p_true[k - 1])
            modes[k] = "vio-only"
        if started:
            r[k] = session.r_true[k]
            registered[k] = True
    sigma = np.where(have, 1.0 / np.sqrt(np.where(have, sw_h, 1.0)), np.nan)
    return Estimates(session.t, registered, p, r, modes, sigma, np.where(registered, 0.0, np.nan))


def latest_fix_estimates(session: Session) -> Estimates:
    """The floor: the smoothed oracle with a window of one fix (the latest usable one to arrive; with
    none usable, under the deck or while the receiver lies, dead reckoning as there)."""
    return oracle_estimates(session, window_max_fixes=1)


def estimates_to_lines(session: Session, est: Estimates) -> list[dict]:
    """The estimates in the replay CLI's output format (for writing, or to exercise the parser)."""
    from campata.sim.rotations import quat_from_matrix
    from bench.registration_scoring import to_frame_rotation

    out = []
    ok = np.all(np.isfinite(est.p), axis=1)
    lat = np.full(len(est.t), np.nan)
    lon = np.full(len(est.t), np.nan)
    alt = np.full(len(est.t), np.nan)
    q = np.full((len(est.t), 4), np.nan)
    if ok.any():
        la, lo, h = session.frame.to_geodetic(est.p[ok])
        lat[ok], lon[ok], alt[ok] = la, lo, h - session.geoid_undulation_m
        # Scoring-frame rotation -> ENU at the estimated position.
        r_local = np.transpose(to_frame_rotation(session.frame, la, lo, np.repeat(np.eye(3)[None], ok.sum(), 0)), (0, 2, 1))
        q[ok] = quat_from_matrix(r_local @ est.r[ok])
    for k in range(len(est.t)):
        if ok[k]:
            out.append({"t": float(est.t[k]), "lat": float(lat[k]), "lon": float(lon[k]), "alt": float(alt[k]),
                        "q": dict(zip("xyzw", map(float, q[k]))), "mode": est.mode[k],
                        "sigma_pos_m": None if not np.isfinite(est.sigma_pos_m[k]) else float(est.sigma_pos_m[k]),
                        "sigma_heading_deg": 0.0, "status": "green"})
        else:
            out.append({"t": float(est.t[k]), "lat": None, "lon": None, "alt": None, "q": None, "mode": est.mode[k],
                        "sigma_pos_m": None, "sigma_heading_deg": None, "status": "red"})
    return out
