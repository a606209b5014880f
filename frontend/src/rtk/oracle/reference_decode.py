"""Reference decodes of GNSS receiver logs by pyubx2/pynmeagps/pyrtcm, for the RTK parser tests.

The TypeScript parsers in frontend/src/rtk are checked against these independent decoders (and
against gpsd's .chk files). Usage: ``python reference_decode.py FILE`` prints one JSON document:
the accepted NAV-PVT, NAV-HPPOSLLH, GGA and GST messages with their fields in SI-friendly units,
how many UBX, NMEA and RTCM 3 frames passed their checksums, and where each accepted frame lies in
the file ([offset, length]).
"""

from __future__ import annotations

import json
import sys

from pyubx2 import ERR_IGNORE, NMEA_PROTOCOL, RTCM3_PROTOCOL, UBX_PROTOCOL, VALCKSUM, UBXReader


def _num(value):
    return None if value in ("", None) else float(value)


def decode(path: str) -> dict:
    out: dict = {
        "pvt": [], "hppos": [], "gga": [], "gst": [], "frames": [], "counts": {"ubx": 0, "nmea": 0, "rtcm": 0},
    }
    with open(path, "rb") as stream:
        data = stream.read()
    cursor = 0
    with open(path, "rb") as stream:
        reader = UBXReader(
            stream,
            protfilter=NMEA_PROTOCOL | UBX_PROTOCOL | RTCM3_PROTOCOL,
            validate=VALCKSUM,
            quitonerror=ERR_IGNORE,
        )
        for raw, message in reader:
            if message is None:
                continue
            offset = data.find(raw, cursor)
            out["frames"].append([offset, len(raw)])
            cursor = offset + len(raw)
            if raw[:1] == b"\xb5":
                out["counts"]["ubx"] += 1
            elif raw[:1] == b"$":
                out["counts"]["nmea"] += 1
            elif raw[:1] == b"\xd3":
                out["counts"]["rtcm"] += 1
            identity = message.identity
            if identity == "NAV-PVT":
                out["pvt"].append({
                    "iTOW": raw[6] | raw[7] << 8 | raw[8] << 16 | raw[9] << 24,
                    "lat": message.lat, "lon": message.lon,
                    "height_mm": message.height, "hMSL_mm": message.hMSL,
                    "hAcc_mm": message.hAcc, "vAcc_mm": message.vAcc,
                    "fixType": message.fixType, "carrSoln": message.carrSoln,
                    "gnssFixOK": message.gnssFixOk, "numSV": message.numSV,
                })
            elif identity == "NAV-HPPOSLLH":
                out["hppos"].append({
                    "iTOW": raw[10] | raw[11] << 8 | raw[12] << 16 | raw[13] << 24,
                    "lat": message.lat, "lon": message.lon,
                    "height_mm": message.height, "hMSL_mm": message.hMSL,
                    "hAcc_mm": message.hAcc, "vAcc_mm": message.vAcc,
                })
            elif identity.endswith("GGA") and len(identity) == 5:
                out["gga"].append({
                    "talker": identity[:2], "time": str(message.time),
                    "lat": _num(message.lat), "lon": _num(message.lon), "quality": int(message.quality or 0),
                    "alt": _num(message.alt), "sep": _num(message.sep), "numSV": _num(message.numSV),
                })
            elif identity.endswith("GST") and len(identity) == 5:
                out["gst"].append({
                    "time": str(message.time),
                    "stdLat": _num(message.stdLat), "stdLong": _num(message.stdLong), "stdAlt": _num(message.stdAlt),
                })
    return out


if __name__ == "__main__":
    json.dump(decode(sys.argv[1]), sys.stdout)
