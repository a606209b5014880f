"""The registration benchmark runs end to end, marks targets, and fails only on errors."""

from __future__ import annotations

import json

import numpy as np

import bench.registration as reg


def _figs(p95_c, p95_p, p95_f, ttfr=10.0, heading=0.2):
    def one(p95):
        return {"hologram_3d_cm": {"p50": None, "p95": p95, "max": None}, "ttfr_s": ttfr,
                "heading_deg": {"p95": heading}, "share_registered": 1.0, "max_jump_cm": 0.5}
    return {"campata": one(p95_c), "paper": one(p95_p), "floor": one(p95_f)}


def test_open_sky_targets_compare_against_the_floor_and_the_paper():
    t = {x["target"]: x["result"] for x in reg.targets("open-sky", _figs(5.7, 6.0, 5.0))}
    assert t["p95 hologram error <= 1.15 x floor (cm)"] == "PASS"  # 5.7 <= 5.75
    assert t["campata beats paper (p95 cm)"] == "PASS"
    assert t["heading error p95 <= 0.25 deg"] == "PASS"
    t = {x["target"]: x["result"] for x in reg.targets("open-sky", _figs(5.8, 5.7, 5.0, ttfr=16.0, heading=0.3))}
    assert t["p95 hologram error <= 1.15 x floor (cm)"] == "MISS"
    assert t["campata beats paper (p95 cm)"] == "MISS"
    assert t["registered within 15 s of walking (s)"] == "MISS"
    assert t["heading error p95 <= 0.25 deg"] == "MISS"


def test_where_the_paper_has_no_answer_campata_must_halve_its_p95():
    t = {x["target"]: x["result"] for x in reg.targets("multipath", _figs(6.0, 12.5, 5.0))}
    assert t["campata p95 <= paper p95 / 2 (cm)"] == "PASS" and t["p95 hologram error <= 1.3 x floor (cm)"] == "PASS"
    for name in ("tracking-reset", "tracking-reset-transform"):
        t = {x["target"]: x["result"] for x in reg.targets(name, _figs(6.6, 12.5, 5.0))}
        assert t["campata p95 <= paper p95 / 2 (cm)"] == "MISS" and t["p95 hologram error <= 1.3 x floor (cm)"] == "MISS"


def test_without_the_replay_cli_the_floor_is_still_scored_and_the_run_fails(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(reg, "REPLAY_CLI", reg.REPO / "frontend" / "bin" / "missing-replay.mjs")
    out = tmp_path / "registration.json"
    rc = reg.main(["--quick", "--scenario", "standing", "--out", str(out), "--work-dir", str(tmp_path / "s")])
    assert rc == 1
    res = json.loads(out.read_text())
    floor = res["scenarios"]["standing"]["figures"]["floor"]
    assert floor["hologram_3d_cm"]["p95"] > 0 and floor["share_registered"] == 1.0
    assert "replay CLI" in res["errors"][0]
    printed = capsys.readouterr().out
    assert "hacc" in printed and "1-sigma radial" in printed  # assumptions beside the figures


def test_both_estimators_are_replayed_and_scored_with_targets(tmp_path):
    out = tmp_path / "registration.json"
    rc = reg.main(["--quick", "--scenario", "open-sky", "--out", str(out), "--work-dir", str(tmp_path / "s")])
    assert rc == 0
    sc = json.loads(out.read_text())["scenarios"]["open-sky"]
    for est in ("paper", "campata", "floor"):
        f = sc["figures"][est]
        assert f["frames_scored"] > 10_000 and f["hologram_3d_cm"]["p95"] is not None
    assert sc["ratio_campata_over_paper"]["p95"] > 0
    assert {t["result"] for t in sc["targets"]} <= {"PASS", "MISS"}


def test_sigma_coverage_is_68_95_for_honest_heading_sigmas_and_flags_overconfidence():
    rng = np.random.default_rng(4)
    z = rng.standard_normal(200_000)
    r2 = np.hypot(rng.standard_normal(200_000), rng.standard_normal(200_000)) / np.sqrt(2)
    cov = reg._coverage(z, r2)
    assert abs(cov["heading_within_1_sigma"] - 0.683) < 0.005 and abs(cov["heading_within_2_sigma"] - 0.954) < 0.005
    assert abs(cov["position_h_within_1_sigma"] - 0.632) < 0.005 and abs(cov["position_h_within_2_sigma"] - 0.982) < 0.005
    over = reg._coverage(3 * z, np.array([np.nan]))
    assert over["heading_within_2_sigma"] < 0.5 and over["position_h_within_1_sigma"] is None
