"""Raw Bluetooth LE notifications of a simulated receiver: the fixes of a session as NMEA 0183
sentences (RMC, GGA, GST per epoch) streamed over the Nordic UART Service, split into 20-byte
notifications (the payload of the default 23-byte ATT MTU), as ``ble`` records.

Written beside the parsed ``fix`` records (a recording client logs both), so that a replay can read
the fixes through the real NUS/NMEA parsers. Field formats follow NMEA 0183 v4.11: latitude
``ddmm.mmmmmmm`` and longitude ``dddmm.mmmmmmm`` (high-precision mode, 0.2 mm), heights and GST
sigmas in metres with 3 decimals (so hAcc read back from GST is within 1 mm of the fix record's);
GGA quality 4 RTK fixed, 5 float, 1 single; GST sigma_lat = sigma_lon = hAcc / sqrt 2 (hAcc is the
radial 1-sigma error, see :mod:`.gnss`), sigma_alt = vAcc. The notifications of one epoch arrive
2 ms apart, the last one at the fix's arrival time.

The GGA example of the NMEA reference literature, checksum 47:

>>> nmea_sentence("GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,")
'$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*47\\r\\n'
>>> format_lat(40.86919), format_lon(-179.9999)
(('4052.1514000', 'N'), ('17959.9940000', 'W'))
"""

from __future__ import annotations

import base64
import datetime as dt
import math
from collections.abc import Iterator

NUS_SERVICE = "6e400001-b5a3-f393-e0a9-e50e24dcca9e"
NUS_TX_CHARACTERISTIC = "6e400003-b5a3-f393-e0a9-e50e24dcca9e"
NOTIFICATION_BYTES = 20
CHUNK_SPACING_S = 0.002
GGA_QUALITY = {"fixed": 4, "float": 5, "single": 1}
RMC_MODE = {"fixed": "R", "float": "F", "single": "A"}


def nmea_sentence(body: str) -> str:
    """``$body*CS\\r\\n`` with CS the XOR of the body's characters (NMEA 0183 v4.11, 5.2.1)."""
    cs = 0
    for ch in body.encode("ascii"):
        cs ^= ch
    return f"${body}*{cs:02X}\r\n"


def _dm(value_deg: float, deg_width: int) -> str:
    a = abs(value_deg)
    deg = int(a)
    minutes = round((a - deg) * 60.0, 7)
    if minutes >= 60.0:  # rounding carried into the next degree
        deg, minutes = deg + 1, 0.0
    return f"{deg:0{deg_width}d}{minutes:010.7f}"


def format_lat(lat_deg: float) -> tuple[str, str]:
    return _dm(lat_deg, 2), "N" if lat_deg >= 0 else "S"


def format_lon(lon_deg: float) -> tuple[str, str]:
    return _dm(lon_deg, 3), "E" if lon_deg >= 0 else "W"


def epoch_sentences(
    gnss_time: dt.datetime, lat: float, lon: float, alt_msl: float, geoid_m: float,
    hacc: float, vacc: float, fix: str, satellites: int,
) -> str:
    """RMC, GGA and GST of one epoch."""
    hms = gnss_time.strftime("%H%M%S") + f".{gnss_time.microsecond // 10000:02d}"
    la, ns = format_lat(lat)
    lo, ew = format_lon(lon)
    q = GGA_QUALITY[fix]
    age = "1.0,0000" if fix in ("fixed", "float") else ","
    hdop = 0.5 if fix == "fixed" else min(9.9, 0.8 + hacc / 2)
    sig = hacc / math.sqrt(2.0)
    rms = math.hypot(sig, vacc)
    return (
        nmea_sentence(f"GNRMC,{hms},A,{la},{ns},{lo},{ew},0.0,0.0,{gnss_time.strftime('%d%m%y')},,,{RMC_MODE[fix]},V")
        + nmea_sentence(f"GNGGA,{hms},{la},{ns},{lo},{ew},{q},{satellites:02d},{hdop:.1f},{alt_msl:.3f},M,"
                        f"{geoid_m:.3f},M,{age}")
        + nmea_sentence(f"GNGST,{hms},{rms:.3f},{sig:.3f},{sig:.3f},0.0,{sig:.3f},{sig:.3f},{vacc:.3f}")
    )


def notifications(payload: bytes, t_last: float, t_not_before: float) -> Iterator[tuple[float, bytes]]:
    """Split ``payload`` into 20-byte notifications ending at ``t_last``, none before ``t_not_before``."""
    chunks = [payload[i : i + NOTIFICATION_BYTES] for i in range(0, len(payload), NOTIFICATION_BYTES)]
    start = max(t_last - CHUNK_SPACING_S * (len(chunks) - 1), t_not_before)
    step = (t_last - start) / (len(chunks) - 1) if len(chunks) > 1 else 0.0
    for i, chunk in enumerate(chunks):
        yield (t_last if i == len(chunks) - 1 else start + i * step), chunk


def ble_record(t: float, data: bytes) -> str:
    return ('{"type":"ble","t":%.6f,"service":"%s","characteristic":"%s","data":"%s"}'
            % (t, NUS_SERVICE, NUS_TX_CHARACTERISTIC, base64.b64encode(data).decode("ascii")))
