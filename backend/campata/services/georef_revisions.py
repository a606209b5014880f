"""Field corrections of a model's georeference (the paper's z': the hologram moved vertically until
it sits on the structure, and optionally turned about the vertical), kept as revisions with their
provenance in the knowledge graph, applied to everyone, revertible by a manager.

Each correction is a new revision of the model's georeference: the corrected values become the
model's explicit georeference (the same path as a PATCH: the georeference-dependent work runs
again as a job), and a ``campata:GeoreferenceRevision`` node in the model's revision graph
(``urn:campata:model:{id}:georeference``) records who made it (``prov:wasAttributedTo``), when
(``prov:generatedAtTime``), the offsets, the registration state of the AR page at the time (mode
and sigmas), the previous values, and the revision it follows (``prov:wasRevisionOf``). A revert
is a revision too (``campata:reverts``): it restores the values before the correction it undoes.

Concurrency: a correction or revert names the revision it was made against (``expected_revision``,
0 for none); when another came first it is refused (:class:`StaleRevisionError`), so two
inspectors never silently overwrite each other. All-or-nothing: the revision is written after the
model accepted the new georeference, and the georeference is put back if writing it fails.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from datetime import UTC, datetime
from typing import Any

from campata import vocab
from campata.platform import Platform
from campata.services import models as model_service
from campata.services.errors import InvalidGeoreferenceInputError, PlatformError
from campata.terms import double as _double
from campata.terms import integer as _int
from campata.terms import iri as _iri
from campata.terms import string as _lit
from campata.terms import typed as _typed

C = vocab.CAMPATA
MAX_HEIGHT_OFFSET_M = 20.0
"""A field height correction larger than this is a wrong model, not a registration nudge."""
MAX_YAW_OFFSET_DEG = 10.0

GEOREF_FIELDS = ("latitude_deg", "longitude_deg", "altitude_m", "azimuth_deg", "scale")
REGISTRATION_FIELDS = {
    "mode": ("registrationMode", str),
    "sigma_pos_m": ("positionUncertaintyM", float),
    "sigma_alt_m": ("verticalUncertaintyM", float),
    "sigma_heading_deg": ("headingUncertaintyDeg", float),
    "latitude_deg": ("viewerLatitude", float),
    "longitude_deg": ("viewerLongitude", float),
}
"""What the AR page states of its registration when the correction is made -> graph property."""


class StaleRevisionError(PlatformError):
    """The correction was made against a revision that is no longer the latest."""


class NothingToRevertError(PlatformError):
    """The revision named is not a correction in force."""


class NotGeoreferencedError(PlatformError):
    """The model has no georeference in force to correct."""


@dataclass(frozen=True)
class GeoreferenceRevision:
    number: int
    kind: str
    """correction | revert"""
    author: str
    created_at: str
    georeference: dict[str, float]
    previous: dict[str, float]
    height_offset_m: float
    yaw_offset_deg: float
    registration: dict[str, Any]
    reverts: int | None
    reverted_by: int | None = None

    def to_json(self) -> dict[str, Any]:
        return dict(self.__dict__)


revisions_graph_iri = vocab.model_georeference_iri


def revision_iri(model_id: str, number: int) -> str:
    return f"{revisions_graph_iri(model_id)}:revision:{number}"


def corrected(current: dict[str, float], height_offset_m: float, yaw_offset_deg: float) -> dict[str, float]:
    """The georeference moved up by ``height_offset_m`` and turned clockwise by ``yaw_offset_deg``.

    >>> corrected({"latitude_deg": 40.0, "longitude_deg": 14.0, "altitude_m": 10.0, "azimuth_deg": 359.5, "scale": 1.0}, 0.25, 1.0)
    {'latitude_deg': 40.0, 'longitude_deg': 14.0, 'altitude_m': 10.25, 'azimuth_deg': 0.5, 'scale': 1.0}
    """
    for name, value, limit in (("height_offset_m", height_offset_m, MAX_HEIGHT_OFFSET_M),
                               ("yaw_offset_deg", yaw_offset_deg, MAX_YAW_OFFSET_DEG)):
        if not math.isfinite(value) or abs(value) > limit:
            raise InvalidGeoreferenceInputError(f"{name} must be a finite number within +-{limit:g}, got {value!r}")
    if height_offset_m == 0 and yaw_offset_deg == 0:
        raise InvalidGeoreferenceInputError("a correction needs a height or a yaw offset other than 0")
    out = {k: float(current[k]) for k in GEOREF_FIELDS}
    out["altitude_m"] = out["altitude_m"] + height_offset_m
    out["azimuth_deg"] = (out["azimuth_deg"] + yaw_offset_deg) % 360.0
    return out


def _in_force(platform: Platform, model_id: str) -> dict[str, float]:
    model = model_service.get_model(platform, model_id)
    # The explicit georeference wins as soon as it is set (the job that applies it may still run).
    g = model.explicit_georeference or model.georeference
    if not g or any(g.get(k) is None for k in ("latitude_deg", "longitude_deg")):
        raise NotGeoreferencedError(f"model {model_id!r} has no georeference to correct")
    return {"latitude_deg": g["latitude_deg"], "longitude_deg": g["longitude_deg"], "altitude_m": g.get("altitude_m") or 0.0,
            "azimuth_deg": g.get("azimuth_deg") or 0.0, "scale": g.get("scale") or 1.0}


def list_revisions(platform: Platform, model_id: str) -> list[GeoreferenceRevision]:
    """The model's georeference revisions, newest first (404 for an unknown model)."""
    model_service.get_model(platform, model_id)
    graph = _iri(revisions_graph_iri(model_id))
    rows = platform.graph.select(f"""
PREFIX c: <{C}>
PREFIX prov: <{vocab.PROV}>
SELECT ?n ?kind ?author ?at ?dz ?dyaw ?reverts ?p ?v WHERE {{
  GRAPH {graph} {{
    ?r a c:GeoreferenceRevision ; c:revisionNumber ?n ; c:revisionKind ?kind ; c:authorName ?author ;
       prov:generatedAtTime ?at ; c:heightOffsetM ?dz ; c:yawOffsetDeg ?dyaw .
    OPTIONAL {{ ?r c:reverts ?rv . ?rv c:revisionNumber ?reverts }}
    OPTIONAL {{ ?r ?p ?v . FILTER(STRSTARTS(STR(?p), "{C}")) }}
  }}
}}""")
    by_number: dict[int, dict[str, Any]] = {}
    for row in rows:
        n = int(row["n"])
        r = by_number.setdefault(n, {"number": n, "kind": row["kind"], "author": row["author"], "created_at": str(row["at"]),
                                     "height_offset_m": float(row["dz"]), "yaw_offset_deg": float(row["dyaw"]),
                                     "reverts": int(row["reverts"]) if row["reverts"] is not None else None, "props": {}})
        if row["p"] is not None:
            r["props"][str(row["p"])[len(C):]] = row["v"]
    out = []
    for n in sorted(by_number, reverse=True):
        r = by_number[n]
        props = r.pop("props")
        r["georeference"] = {k: float(props[_camel(k)]) for k in GEOREF_FIELDS}
        r["previous"] = {k: float(props["previous" + _camel(k)[0].upper() + _camel(k)[1:]]) for k in GEOREF_FIELDS}
        r["registration"] = {k: (cast(props[p]) if p in props else None) for k, (p, cast) in REGISTRATION_FIELDS.items()}
        out.append(r)
    reverted = {r["reverts"]: r["number"] for r in out if r["reverts"] is not None}
    return [GeoreferenceRevision(**r, reverted_by=reverted.get(r["number"])) for r in out]


def _camel(field: str) -> str:
    """latitude_deg -> latitudeDeg (the revision's graph property for a georeference field)."""
    head, *rest = field.split("_")
    return head + "".join(p.capitalize() for p in rest)


def _revision_triples(model_id: str, rev: GeoreferenceRevision, reverts: int | None) -> list[str]:
    s = _iri(revision_iri(model_id, rev.number))
    t = [f"{s} {_iri(vocab.RDF + 'type')} {_iri(C + 'GeoreferenceRevision')} .",
         f"{s} {_iri(vocab.RDF + 'type')} {_iri(vocab.PROV + 'Entity')} ."]

    def add(p: str, o: str) -> None:
        t.append(f"{s} {_iri(p)} {o} .")

    add(C + "ofModel", _iri(vocab.model_iri(model_id)))
    add(C + "revisionNumber", _int(rev.number))
    add(C + "revisionKind", _lit(rev.kind))
    add(C + "authorName", _lit(rev.author))
    add(vocab.PROV + "wasAttributedTo", _iri(vocab.user_iri(rev.author)))
    add(vocab.PROV + "generatedAtTime", _typed(rev.created_at, vocab.XSD + "dateTime"))
    add(C + "heightOffsetM", _double(rev.height_offset_m))
    add(C + "yawOffsetDeg", _double(rev.yaw_offset_deg))
    for k in GEOREF_FIELDS:
        name = _camel(k)
        add(C + name, _double(rev.georeference[k]))
        add(C + "previous" + name[0].upper() + name[1:], _double(rev.previous[k]))
    for k, (p, cast) in REGISTRATION_FIELDS.items():
        v = rev.registration.get(k)
        if v is not None:
            add(C + p, _lit(v) if cast is str else _double(float(v)))
    if rev.number > 1:
        add(vocab.PROV + "wasRevisionOf", _iri(revision_iri(model_id, rev.number - 1)))
    if reverts is not None:
        add(C + "reverts", _iri(revision_iri(model_id, reverts)))
    return t


def _check_registration(registration: dict[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, (_, cast) in REGISTRATION_FIELDS.items():
        v = registration.get(k)
        if v is None:
            continue
        if cast is float and (not isinstance(v, (int, float)) or not math.isfinite(v)):
            raise InvalidGeoreferenceInputError(f"registration.{k} must be a finite number")
        out[k] = cast(v)
    return out


def _apply(platform: Platform, model_id: str, values: dict[str, float], rev: GeoreferenceRevision,
           reverts: int | None, previous: dict[str, float]):
    georef = model_service.explicit_georeference(values["latitude_deg"], values["longitude_deg"], values["altitude_m"],
                                                 values["azimuth_deg"], values["scale"])
    updated, job = model_service.update_model(platform, model_id, georeference=georef)
    try:
        platform.graph.update(f"INSERT DATA {{ GRAPH {_iri(revisions_graph_iri(model_id))} {{\n"
                              + "\n".join(_revision_triples(model_id, rev, reverts)) + "\n} }")
    except BaseException:
        back = model_service.explicit_georeference(previous["latitude_deg"], previous["longitude_deg"], previous["altitude_m"],
                                                   previous["azimuth_deg"], previous["scale"])
        model_service.update_model(platform, model_id, georeference=back)
        raise
    return updated, job


def _latest(platform: Platform, model_id: str, expected_revision: int) -> list[GeoreferenceRevision]:
    revisions = list_revisions(platform, model_id)
    latest = revisions[0].number if revisions else 0
    if expected_revision != latest:
        raise StaleRevisionError(f"the georeference is at revision {latest}, not {expected_revision}: "
                                 "someone corrected it meanwhile; reload the model and correct again")
    return revisions


def correct_georeference(platform: Platform, model_id: str, *, height_offset_m: float, yaw_offset_deg: float = 0.0,
                         registration: dict[str, Any], author: str, expected_revision: int):
    """A field correction: the model's georeference moved and turned by the offsets, as a new revision.
    Returns (revision, model, job)."""
    revisions = _latest(platform, model_id, expected_revision)
    previous = _in_force(platform, model_id)
    values = corrected(previous, height_offset_m, yaw_offset_deg)
    rev = GeoreferenceRevision(number=(revisions[0].number if revisions else 0) + 1, kind="correction", author=author,
                               created_at=datetime.now(UTC).isoformat(timespec="milliseconds").replace("+00:00", "Z"),
                               georeference=values, previous=previous, height_offset_m=height_offset_m,
                               yaw_offset_deg=yaw_offset_deg, registration=_check_registration(registration), reverts=None)
    model, job = _apply(platform, model_id, values, rev, None, previous)
    return rev, model, job


def revert_correction(platform: Platform, model_id: str, number: int, *, author: str, expected_revision: int):
    """Undo correction ``number`` (it must be the one in force: the latest revision, a correction):
    its previous values come back, as a new revision. Returns (revision, model, job)."""
    revisions = _latest(platform, model_id, expected_revision)
    target = next((r for r in revisions if r.number == number), None)
    if target is None or target.kind != "correction" or target.number != revisions[0].number:
        raise NothingToRevertError(f"revision {number} is not the correction in force; only the latest correction can be reverted")
    current = _in_force(platform, model_id)
    rev = GeoreferenceRevision(number=revisions[0].number + 1, kind="revert", author=author,
                               created_at=datetime.now(UTC).isoformat(timespec="milliseconds").replace("+00:00", "Z"),
                               georeference=dict(target.previous), previous=current,
                               height_offset_m=-target.height_offset_m, yaw_offset_deg=-target.yaw_offset_deg,
                               registration={}, reverts=number)
    model, job = _apply(platform, model_id, target.previous, rev, number, current)
    return rev, model, job
