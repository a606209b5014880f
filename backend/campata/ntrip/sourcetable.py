"""NTRIP source tables (NTRIP 2.0, RTCM 10410.1 Annex: STR, CAS and NET records).

A caster lists its mountpoints as ``;``-separated records ending with ``ENDSOURCETABLE``:

>>> table = parse_sourcetable(
...     "STR;NAPL00ITA0;Napoli;RTCM 3.3;1005(10),1077(1);2;GPS+GLO+GAL;EUREF;ITA;40.84;14.25;0;0;"
...     "sNTRIP;none;B;N;5600;\\r\\nENDSOURCETABLE\\r\\n")
>>> s = table.streams[0]
>>> (s.mountpoint, s.format, s.latitude, s.longitude, s.nmea, s.authentication)
('NAPL00ITA0', 'RTCM 3.3', 40.84, 14.25, False, 'B')
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class StreamRecord:
    """One ``STR`` record: a mountpoint."""

    mountpoint: str
    identifier: str = ""
    format: str = ""
    format_details: str = ""
    carrier: int | None = None
    nav_system: str = ""
    network: str = ""
    country: str = ""
    latitude: float | None = None
    longitude: float | None = None
    nmea: bool = False
    """The caster wants the rover's GGA (virtual reference station networks)."""
    solution: int | None = None
    generator: str = ""
    compression: str = ""
    authentication: str = ""
    """N none, B HTTP Basic, D HTTP Digest."""
    fee: bool = False
    bitrate: int | None = None
    misc: str = ""


@dataclass(frozen=True)
class CasterRecord:
    host: str
    port: int | None
    identifier: str = ""
    operator: str = ""
    country: str = ""
    latitude: float | None = None
    longitude: float | None = None


@dataclass(frozen=True)
class NetworkRecord:
    identifier: str
    operator: str = ""
    authentication: str = ""
    fee: bool = False


@dataclass
class SourceTable:
    streams: list[StreamRecord] = field(default_factory=list)
    casters: list[CasterRecord] = field(default_factory=list)
    networks: list[NetworkRecord] = field(default_factory=list)
    complete: bool = False
    """True when ``ENDSOURCETABLE`` was seen (a cut-off table is still returned, marked incomplete)."""


def _float(text: str) -> float | None:
    try:
        return float(text)
    except ValueError:
        return None


def _int(text: str) -> int | None:
    try:
        return int(text)
    except ValueError:
        return None


def parse_sourcetable(text: str) -> SourceTable:
    """Parses the records of a source table; unknown or short records are skipped."""
    table = SourceTable()
    for raw in text.splitlines():
        line = raw.strip()
        if not line:
            continue
        if line.startswith("ENDSOURCETABLE"):
            table.complete = True
            break
        f = line.split(";")
        kind = f[0]
        f += [""] * 19
        if kind == "STR" and f[1]:
            table.streams.append(StreamRecord(
                mountpoint=f[1], identifier=f[2], format=f[3], format_details=f[4], carrier=_int(f[5]),
                nav_system=f[6], network=f[7], country=f[8], latitude=_float(f[9]), longitude=_float(f[10]),
                nmea=f[11] == "1", solution=_int(f[12]), generator=f[13], compression=f[14],
                authentication=f[15], fee=f[16] == "Y", bitrate=_int(f[17]), misc=";".join(x for x in f[18:] if x),
            ))
        elif kind == "CAS" and f[1]:
            table.casters.append(CasterRecord(
                host=f[1], port=_int(f[2]), identifier=f[3], operator=f[4], country=f[6],
                latitude=_float(f[7]), longitude=_float(f[8]),
            ))
        elif kind == "NET" and f[1]:
            table.networks.append(NetworkRecord(identifier=f[1], operator=f[2], authentication=f[3], fee=f[4] == "Y"))
    return table
