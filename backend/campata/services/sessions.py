"""Recorded field sessions: a session log (JSON Lines, the format of
``frontend/src/session/session-log.schema.json``) uploaded by the AR page, kept in the lake
(``sessions/{sha256}.jsonl``) with its metadata in the knowledge graph (named graph
``urn:campata:sessions``): who uploaded it and when, its duration, record counts, receiver and device
(from its meta line), where it started (the first fix) and the scene of the nearest model there.
Sessions are listed, read and downloaded; ``campata-replay`` and the page harness replay them.

Idempotent: a session is named by the SHA-256 of its bytes; the same bytes again give the stored
one. A log that is not a session log (no meta line first, a line that is not a JSON object, a
record without a type or a time, times going back) is refused with the line it failed at, and
nothing is stored. The lake object is written before the graph row, and removed if that fails.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass
from datetime import UTC, datetime
from typing import Any

from campata import vocab
from campata.platform import Platform
from campata.services.errors import NotFoundError, PlatformError
from campata.terms import double as _double
from campata.terms import integer as _int
from campata.terms import iri as _iri
from campata.terms import string as _lit
from campata.terms import typed as _typed

C = vocab.CAMPATA
SESSIONS_GRAPH = "urn:campata:sessions"
SCENE_RADIUS_M = 200.0
"""A session belongs to the scene of the nearest model within the paper's S_max of its first fix."""


class InvalidSessionError(PlatformError):
    """The upload is not a session log; the message names the line."""


class SessionNotFoundError(NotFoundError):
    def __init__(self, session_id: str) -> None:
        super().__init__(f"no session {session_id!r}")


@dataclass(frozen=True)
class SessionSummary:
    id: str
    author: str
    uploaded_at: str
    size_bytes: int
    duration_s: float
    records: dict[str, int]
    source: str
    created: str | None
    receiver: dict[str, Any] | None
    device: dict[str, Any] | None
    start_latitude_deg: float | None
    start_longitude_deg: float | None
    scene_id: str | None

    def to_json(self) -> dict[str, Any]:
        return dict(self.__dict__)


def session_iri(session_id: str) -> str:
    return f"urn:campata:session:{session_id}"


def lake_key(session_id: str) -> str:
    return f"sessions/{session_id}.jsonl"


def summarize(data: bytes) -> dict[str, Any]:
    """Checks the log's shape and sums it up: meta fields, duration, record counts, the first fix.

    >>> s = summarize(b'{"type":"meta","format":"campata-session","version":1,"source":"device"}\\n{"type":"xr","t":1.5}\\n{"type":"xr","t":3.0}\\n')
    >>> s["duration_s"], s["records"]
    (1.5, {'xr': 2})
    >>> summarize(b'{"type":"xr","t":1}\\n')
    Traceback (most recent call last):
    ...
    campata.services.sessions.InvalidSessionError: line 1: the first line must be the meta record of a campata-session log
    """
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise InvalidSessionError(f"the log is not UTF-8 text (byte {e.start})") from None
    meta: dict[str, Any] | None = None
    counts: dict[str, int] = {}
    first_t = last_t = None
    first_fix: tuple[float, float] | None = None
    for n, line in enumerate(text.splitlines(), start=1):
        if not line.strip():
            continue
        try:
            record = json.loads(line)
        except json.JSONDecodeError as e:
            raise InvalidSessionError(f"line {n}: not JSON ({e.msg})") from None
        if not isinstance(record, dict) or not isinstance(record.get("type"), str):
            raise InvalidSessionError(f"line {n}: a record must be a JSON object with a type")
        if meta is None:
            if record.get("type") != "meta" or record.get("format") != "campata-session" or record.get("version") != 1:
                raise InvalidSessionError(f"line {n}: the first line must be the meta record of a campata-session log")
            meta = record
            continue
        t = record.get("t")
        if isinstance(t, bool) or not isinstance(t, (int, float)) or not math.isfinite(t) or t < 0:
            raise InvalidSessionError(f"line {n}: a {record['type']} record needs a time t >= 0")
        if last_t is not None and t < last_t:
            raise InvalidSessionError(f"line {n}: time {t} s is earlier than the previous record's {last_t} s")
        first_t = t if first_t is None else first_t
        last_t = t
        counts[record["type"]] = counts.get(record["type"], 0) + 1
        if first_fix is None and record["type"] == "fix" and isinstance(record.get("lat"), (int, float)) and isinstance(record.get("lon"), (int, float)):
            first_fix = (float(record["lat"]), float(record["lon"]))
    if meta is None:
        raise InvalidSessionError("the log is empty: no meta line")
    return {
        "meta": meta, "records": counts, "duration_s": (last_t - first_t) if first_t is not None else 0.0,
        "first_fix": first_fix,
    }


def _scene_at(platform: Platform, fix: tuple[float, float] | None, choosable: set[str] | None = None) -> str | None:
    """The scene of the nearest model to the first fix, among ``choosable`` scenes (None: any)."""
    if fix is None:
        return None
    near = [n for n in platform.index.models_near(fix[0], fix[1], SCENE_RADIUS_M)
            if choosable is None or n.model.scene_id in choosable]
    return near[0].model.scene_id if near else None


def _triples(s: SessionSummary) -> list[str]:
    subject = _iri(session_iri(s.id))
    t: list[str] = []

    def add(p: str, o: str) -> None:
        t.append(f"{subject} {_iri(p)} {o} .")

    add(vocab.RDF + "type", _iri(C + "Session"))
    add(vocab.RDF + "type", _iri(vocab.PROV + "Entity"))
    add(C + "sha256", _lit(s.id))
    add(C + "byteSize", _int(s.size_bytes))
    add(C + "durationS", _double(s.duration_s))
    add(C + "recordCounts", _typed(json.dumps(s.records, sort_keys=True), vocab.RDF + "JSON"))
    add(C + "sessionSource", _lit(s.source))
    add(C + "authorName", _lit(s.author))
    add(vocab.DCTERMS + "creator", _iri(vocab.user_iri(s.author)))
    add(vocab.PROV + "wasAttributedTo", _iri(vocab.user_iri(s.author)))
    add(vocab.DCTERMS + "dateSubmitted", _typed(s.uploaded_at, vocab.XSD + "dateTime"))
    if s.created:
        add(vocab.DCTERMS + "created", _lit(s.created))
    if s.receiver is not None:
        add(C + "receiver", _typed(json.dumps(s.receiver, sort_keys=True), vocab.RDF + "JSON"))
    if s.device is not None:
        add(C + "device", _typed(json.dumps(s.device, sort_keys=True), vocab.RDF + "JSON"))
    if s.start_latitude_deg is not None:
        add(C + "startLatitude", _double(s.start_latitude_deg))
        add(C + "startLongitude", _double(s.start_longitude_deg))
    if s.scene_id is not None:
        add(C + "inScene", _iri(vocab.scene_iri(s.scene_id)))
    add(C + "original", _iri(f"urn:campata:lake:{lake_key(s.id)}"))
    return t


def _utc_ms(instant: datetime) -> str:
    """An instant as the API writes it, to the millisecond in UTC: the graph store gives it back in
    canonical form, without trailing zeros (…28.770Z reads …28.77Z).

    >>> _utc_ms(datetime.fromisoformat("2026-12-20T03:29:28.77Z"))
    '2026-12-20T03:29:28.770Z'
    """
    return instant.astimezone(UTC).isoformat(timespec="milliseconds").replace("+00:00", "Z")


MAX_META_FIELD_BYTES = 64 * 1024
"""The most of a meta record's ``created``, ``source``, ``receiver`` or ``device`` kept in the graph
(a receiver or device says what it is in a few hundred bytes; the graph store reads at most 16 MiB
per statement)."""


def _check_meta_sizes(meta: dict[str, Any]) -> None:
    for field in ("created", "source", "receiver", "device"):
        value = meta.get(field)
        size = len(value.encode() if isinstance(value, str) else json.dumps(value).encode()) if value is not None else 0
        if size > MAX_META_FIELD_BYTES:
            raise InvalidSessionError(
                f"line 1: the meta record's {field} takes {size} bytes; at most {MAX_META_FIELD_BYTES} are kept")


def create_session(platform: Platform, data: bytes, *, author: str,
                   choosable_scenes: set[str] | None = None) -> tuple[SessionSummary, bool]:
    """Stores a session log; returns (summary, created). The same bytes again: (stored one, False).
    Its scene is that of the model nearest its first fix among ``choosable_scenes`` (None: any)."""
    session_id = hashlib.sha256(data).hexdigest()
    try:
        return get_session(platform, session_id), False
    except SessionNotFoundError:
        pass
    info = summarize(data)
    meta = info["meta"]
    _check_meta_sizes(meta)
    summary = SessionSummary(
        id=session_id, author=author, uploaded_at=_utc_ms(datetime.now(UTC)),
        size_bytes=len(data), duration_s=float(info["duration_s"]), records=info["records"], source=str(meta.get("source")),
        created=meta.get("created") if isinstance(meta.get("created"), str) else None,
        receiver=meta.get("receiver") if isinstance(meta.get("receiver"), dict) else None,
        device=meta.get("device") if isinstance(meta.get("device"), dict) else None,
        start_latitude_deg=info["first_fix"][0] if info["first_fix"] else None,
        start_longitude_deg=info["first_fix"][1] if info["first_fix"] else None,
        scene_id=_scene_at(platform, info["first_fix"], choosable_scenes),
    )
    platform.lake.put_bytes(lake_key(session_id), data, "application/jsonl")
    try:
        platform.graph.update(f"INSERT DATA {{ GRAPH {_iri(SESSIONS_GRAPH)} {{\n" + "\n".join(_triples(summary)) + "\n} }")
    except BaseException:
        platform.lake.delete(lake_key(session_id))
        raise
    return summary, True


_SELECT = f"""
PREFIX c: <{C}>
PREFIX dcterms: <{vocab.DCTERMS}>
SELECT ?s ?sha ?author ?at ?size ?duration ?counts ?source ?created ?receiver ?device ?lat ?lon ?scene WHERE {{
  GRAPH <{SESSIONS_GRAPH}> {{
    ?s a c:Session ; c:sha256 ?sha ; c:authorName ?author ; dcterms:dateSubmitted ?at ; c:byteSize ?size ;
       c:durationS ?duration ; c:recordCounts ?counts ; c:sessionSource ?source .
    OPTIONAL {{ ?s dcterms:created ?created }}
    OPTIONAL {{ ?s c:receiver ?receiver }}
    OPTIONAL {{ ?s c:device ?device }}
    OPTIONAL {{ ?s c:startLatitude ?lat ; c:startLongitude ?lon }}
    OPTIONAL {{ ?s c:inScene ?scene }}
    FILTER_HERE
  }}
}} ORDER BY DESC(?at)"""


def _summary(row: dict[str, Any]) -> SessionSummary:
    scene = row["scene"]
    prefix = vocab.scene_iri("")
    return SessionSummary(
        id=row["sha"], author=row["author"], uploaded_at=_utc_ms(datetime.fromisoformat(str(row["at"]))), size_bytes=int(row["size"]),
        duration_s=float(row["duration"]), records=json.loads(str(row["counts"])), source=row["source"],
        created=row["created"], receiver=json.loads(str(row["receiver"])) if row["receiver"] is not None else None,
        device=json.loads(str(row["device"])) if row["device"] is not None else None,
        start_latitude_deg=row["lat"], start_longitude_deg=row["lon"],
        scene_id=str(scene)[len(prefix):] if scene is not None else None,
    )


def list_sessions(platform: Platform, scene_id: str | None = None) -> list[SessionSummary]:
    """Sessions, newest upload first; only a scene's with ``scene_id``."""
    where = f"FILTER(?scene = <{vocab.scene_iri(scene_id)}>)" if scene_id is not None else ""
    return [_summary(r) for r in platform.graph.select(_SELECT.replace("FILTER_HERE", where))]


def get_session(platform: Platform, session_id: str) -> SessionSummary:
    if len(session_id) != 64 or any(c not in "0123456789abcdef" for c in session_id):
        raise SessionNotFoundError(session_id)
    rows = platform.graph.select(_SELECT.replace("FILTER_HERE", f'FILTER(?sha = "{session_id}")'))
    if not rows:
        raise SessionNotFoundError(session_id)
    return _summary(rows[0])


def open_session(platform: Platform, session_id: str):
    """The stored log as a binary stream."""
    get_session(platform, session_id)
    return platform.lake.open(lake_key(session_id))
