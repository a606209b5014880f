"""Simulated sessions can carry the fixes as raw NUS notifications of NMEA sentences, which decode
back to the parsed fix records and go through the replay's real parsers."""

from __future__ import annotations

import base64
import json
import math
import subprocess
from pathlib import Path

import pytest
from jsonschema import Draft202012Validator

from campata.sim import simulate, write_session
from campata.sim.ble import NOTIFICATION_BYTES, NUS_SERVICE, NUS_TX_CHARACTERISTIC

REPO = Path(__file__).resolve().parents[3]


@pytest.fixture(scope="module")
def ble_session(tmp_path_factory):
    path = tmp_path_factory.mktemp("ble") / "antimeridian-ble.jsonl"
    write_session(simulate("antimeridian-high-latitude", 2, duration_s=240, ble="nmea"), path)
    return path, [json.loads(line) for line in path.read_text().splitlines()]


def _dm_to_deg(value: str, hemi: str) -> float:
    deg_len = 2 if hemi in "NS" else 3
    v = int(value[:deg_len]) + float(value[deg_len:]) / 60.0
    return -v if hemi in "SW" else v


def _sentences(recs):
    text = b"".join(base64.b64decode(r["data"]) for r in recs if r["type"] == "ble").decode("ascii")
    out = []
    for line in text.split("\r\n"):
        if not line:
            continue
        body, cs = line[1:].split("*")
        x = 0
        for ch in body.encode():
            x ^= ch
        assert line[0] == "$" and int(cs, 16) == x, line
        out.append(body.split(","))
    return out


def test_the_nmea_stream_decodes_back_to_the_fix_records(ble_session):
    _, recs = ble_session
    fixes = [r for r in recs if r["type"] == "fix"]
    sentences = _sentences(recs)
    gga = [s for s in sentences if s[0] == "GNGGA"]
    gst = [s for s in sentences if s[0] == "GNGST"]
    rmc = [s for s in sentences if s[0] == "GNRMC"]
    assert len(gga) == len(gst) == len(rmc) == len(fixes)
    quality = {"fixed": "4", "float": "5", "single": "1"}
    lons = set()
    for f, g, s in zip(fixes, gga, gst):
        assert g[1] == s[1] == f["gnss_time"][11:19].replace(":", "") + "." + f["gnss_time"][20:22]
        lat = _dm_to_deg(g[2], g[3])
        lon = _dm_to_deg(g[4], g[5])
        lons.add(g[5])
        # 1e-7 arc-minutes is 0.19 mm of latitude.
        assert abs(lat - f["lat"]) * 111_320 < 5e-4 and abs(lon - f["lon"]) * 111_320 * math.cos(math.radians(lat)) < 5e-4
        assert float(g[9]) == pytest.approx(f["alt"], abs=6e-4)  # 3 vs 4 decimals: 0.55 mm
        assert float(g[9]) + float(g[11]) == pytest.approx(f["alt_ellipsoid"], abs=1e-3)
        assert g[6] == quality[f["fix"]]
        hacc = math.hypot(float(s[6]), float(s[7]))
        assert hacc == pytest.approx(f["hacc"], abs=1e-3)
        assert float(s[8]) == pytest.approx(f["vacc"], abs=5e-4)
    assert lons == {"E", "W"}  # the route crosses the antimeridian


def test_notifications_are_20_bytes_and_the_last_of_an_epoch_arrives_with_its_fix(ble_session, schema):
    _, recs = ble_session
    validator = Draft202012Validator(schema)
    last_ble = None
    for r in recs:
        if r["type"] == "ble":
            assert r["service"] == NUS_SERVICE and r["characteristic"] == NUS_TX_CHARACTERISTIC
            assert len(base64.b64decode(r["data"])) <= NOTIFICATION_BYTES
            assert not list(validator.iter_errors(r))
            last_ble = r
        elif r["type"] == "fix":
            assert last_ble is not None and last_ble["t"] == r["t"]
    assert recs[0]["receiver"]["transport"] == "nus"


def test_adding_the_ble_stream_changes_nothing_else():
    plain = [line for line in simulate("multipath", 4, duration_s=90).lines()]
    with_ble = [line for line in simulate("multipath", 4, duration_s=90, ble="nmea").lines() if '"type":"ble"' not in line]
    assert plain[1:] == with_ble[1:]
    with pytest.raises(ValueError, match="'nmea'"):
        simulate("open-sky", 1, ble="ubx-binary")


def test_the_replay_reads_every_fix_from_the_ble_stream(ble_session, tmp_path):
    path, recs = ble_session
    proc = subprocess.run(["node", "frontend/bin/campata-replay.mjs", str(path), "--estimator", "paper",
                           "--out", str(tmp_path / "out.jsonl")], cwd=REPO, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    n_fix = sum(r["type"] == "fix" for r in recs)
    assert f"{n_fix} fixes from ble records" in proc.stderr
