"""``campata fsck``: find, and with ``repair`` mend, every mismatch between the data lake, the
knowledge graph and the index.

What is checked (each finding a :class:`Problem` of one ``kind``):

photos
  ``open-ingest``            an ingest intent whose process died (a half-written photo): rolled back;
  ``image-not-indexed``      a photo in the graph that the index lacks (the API would answer 404):
                             its index rows rebuilt from the graph when its original is in the lake,
                             else its triples removed;
  ``image-not-in-graph``     an index record without triples: they are written again from the record
                             and the original's metadata, or the record goes when the original is gone;
  ``image-duplicate-value``  a photo with two values of a property it has once (two
                             ``dcterms:dateSubmitted``): the index's value, else the earliest, is kept;
  ``image-in-two-graphs``    one photo's triples in two graphs: those of the graph the index names
                             (else the first) are kept;
  ``image-missing-object``   a record whose web copy or thumbnail is missing: made again from the
                             original; ``image-without-original``: the photo is removed (reported lost);
  ``orphan-image-object``    a lake object of a photo that neither graph nor index holds: removed;
models
  ``orphan-model-graph``     a model graph of no model in the index: dropped;
  ``model-without-graph``    a parsed model whose graph is empty: parsed again (a job);
  ``model-stuck``            a model queued or parsing with no job running for it: queued again;
  ``orphan-model-object``    an IFC file or a model's object in the lake no model refers to: removed;
field sessions
  ``session-without-object`` a recorded session in the graph whose log is missing from the lake: its
                             record is removed (reported lost);
  ``session-duplicate-value`` a session with two values of a property it has once (two uploads of
                             the same log at once): the earliest ``dateSubmitted`` is kept, of the
                             other values the smallest, with one author throughout;
  ``orphan-session-object``  a log under ``sessions/`` that no session record names (an upload cut
                             short between its object and its record, which was never acknowledged):
                             removed once it is older than ``upload_grace_s``; a younger one may be
                             an upload finishing right now and is left for a later run.

Read-only without ``repair``; repairs use the same idempotent steps as the use cases, so fsck can
run while the platform serves (a photo being ingested right now holds a live intent and is left
alone).
"""

from __future__ import annotations

import logging
from collections import defaultdict
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from campata import vocab
from campata.services import image_graph

if TYPE_CHECKING:
    from campata.platform import Platform

log = logging.getLogger(__name__)

SINGLE_VALUED = ("sha256", "title", "format", "byteSize", "widthPx", "heightPx", "registrationStatus",
                 "dateSubmitted", "metadata", "intrinsicsData", "original", "webImage", "thumbnail")
"""Properties a photo has exactly once (local names; ``title``, ``format`` and ``dateSubmitted`` are
DCTERMS', the others Campata's)."""


def _property(name: str) -> str:
    return (vocab.DCTERMS if name in ("title", "format", "dateSubmitted") else vocab.CAMPATA) + name


@dataclass(frozen=True)
class Problem:
    kind: str
    subject: str
    """The photo's SHA-256, the model id, the lake key or the graph IRI."""
    detail: str


@dataclass
class FsckReport:
    problems: list[Problem] = field(default_factory=list)
    checked: dict[str, int] = field(default_factory=dict)
    """How many photos, models, lake objects and graphs were looked at."""

    @property
    def clean(self) -> bool:
        return not self.problems

    def by_kind(self) -> dict[str, list[Problem]]:
        out: dict[str, list[Problem]] = defaultdict(list)
        for p in self.problems:
            out[p.kind].append(p)
        return dict(out)


# ---- what the stores hold -------------------------------------------------------------------------

@dataclass
class _Photos:
    graphs: dict[str, set[str]]
    """sha -> the graphs holding the photo."""
    duplicates: dict[str, dict[str, list[str]]]
    """sha -> property -> its values (N-Triples terms), for properties with more than one."""
    indexed: dict[str, object]
    """sha -> ImageRecord."""
    objects: dict[str, set[str]]
    """sha -> its lake keys present."""
    live: set[str]
    dead: list


def _photos(platform: Platform) -> _Photos:
    from campata.services.images import image_store

    store = image_store(platform)
    graphs: dict[str, set[str]] = defaultdict(set)
    for r in platform.graph.select(
            f"SELECT ?g ?sha WHERE {{ GRAPH ?g {{ ?img a <{vocab.CAMPATA}Image> ; <{vocab.CAMPATA}sha256> ?sha }} }}"):
        graphs[str(r["sha"])].add(str(r["g"]))
    values = " ".join(f"<{_property(n)}>" for n in SINGLE_VALUED)
    duplicates: dict[str, dict[str, list[str]]] = defaultdict(dict)
    rows = platform.graph.select(
        f"SELECT ?sha ?p (GROUP_CONCAT(?v; separator='\\u001f') AS ?vs) (COUNT(DISTINCT ?o) AS ?n) WHERE {{"
        f" GRAPH ?g {{ ?img a <{vocab.CAMPATA}Image> ; <{vocab.CAMPATA}sha256> ?sha ; ?p ?o }}"
        f" VALUES ?p {{ {values} }} BIND(STR(?o) AS ?v) }} GROUP BY ?sha ?p HAVING (COUNT(DISTINCT ?o) > 1)")
    for r in rows:
        duplicates[str(r["sha"])][str(r["p"])] = sorted(set(str(r["vs"]).split("\u001f")))
    records, _ = store.query(limit=10_000_000)
    indexed = {rec.sha256: rec for rec in records}
    objects: dict[str, set[str]] = defaultdict(set)
    for info in platform.lake.list("images/"):
        parts = info.key.split("/")
        if len(parts) >= 3:
            objects[parts[2]].add(info.key)
    intents = store.intents()
    dead = store.abandoned_intents()
    dead_shas = {i.sha256 for i in dead}
    live = {i.sha256 for i in intents if i.sha256 not in dead_shas}
    return _Photos(dict(graphs), dict(duplicates), indexed, dict(objects), live, dead)


def _check_photos(platform: Platform, report: FsckReport) -> None:
    from campata.services.images import lake_keys

    ph = _photos(platform)
    add = report.problems.append
    for intent in ph.dead:
        add(Problem("open-ingest", intent.sha256, f"an ingest of {intent.owner or 'an unknown process'} that died"))
    in_progress = ph.live | {i.sha256 for i in ph.dead}
    for sha, graphs in sorted(ph.graphs.items()):
        if sha in in_progress:
            continue
        if sha not in ph.indexed:
            add(Problem("image-not-indexed", sha, f"in {', '.join(sorted(graphs))} but not in the index"))
        if len(graphs) > 1:
            add(Problem("image-in-two-graphs", sha, ", ".join(sorted(graphs))))
        for prop, vals in sorted(ph.duplicates.get(sha, {}).items()):
            add(Problem("image-duplicate-value", sha, f"{len(vals)} values of <{prop}>: {', '.join(vals)[:300]}"))
    for sha, rec in sorted(ph.indexed.items()):
        if sha in in_progress:
            continue
        if sha not in ph.graphs:
            add(Problem("image-not-in-graph", sha, "in the index but not in the graph"))
        present = ph.objects.get(sha, set())
        keys = lake_keys(sha)
        if keys["original"] not in present:
            add(Problem("image-without-original", sha, f"{keys['original']} is missing from the lake"))
        elif missing := sorted(k for k in (keys["web"], keys["thumbnail"]) if k not in present):
            add(Problem("image-missing-object", sha, ", ".join(missing)))
    for sha, keys in sorted(ph.objects.items()):
        if sha not in ph.indexed and sha not in ph.graphs and sha not in in_progress:
            for key in sorted(keys):
                add(Problem("orphan-image-object", key, "held by no photo of the graph or the index"))
    report.checked.update(photos_in_graph=len(ph.graphs), photos_indexed=len(ph.indexed),
                          photo_objects=sum(len(k) for k in ph.objects.values()))


def _check_models(platform: Platform, report: FsckReport) -> None:
    from campata.services.models import BUSY_STATUSES, model_prefix

    add = report.problems.append
    models = {m.id: m for m in platform.index.list_models(include_hidden=True)}
    prefix = vocab.model_iri("")
    graphs = {g[len(prefix):] for g in platform.graph.named_graphs() if g.startswith(prefix)}
    for model_id in sorted(graphs - set(models)):
        add(Problem("orphan-model-graph", vocab.model_iri(model_id), "a model graph of no model in the index"))
    for m in sorted(models.values(), key=lambda m: m.id):
        if m.status in ("ready", "not_georeferenced") and m.id not in graphs:
            add(Problem("model-without-graph", m.id, f"model '{m.name}' is {m.status} but its graph is empty"))
        if m.status in BUSY_STATUSES:
            job = platform.index.get_job(m.job_id) if m.job_id else None
            if job is None or job.finished:
                add(Problem("model-stuck", m.id, f"model '{m.name}' is {m.status} with no job running for it"))
    referenced = {m.source_key for m in models.values()} | {m.boxes_key for m in models.values() if m.boxes_key}
    count = 0
    for prefix_key in ("ifc/", "models/"):
        for info in platform.lake.list(prefix_key):
            count += 1
            owner = info.key.split("/")[1] if prefix_key == "models/" else None
            if info.key in referenced or (owner is not None and owner in models
                                          and info.key.startswith(model_prefix(owner))):
                continue
            add(Problem("orphan-model-object", info.key, "no model refers to it"))
    report.checked.update(models=len(models), model_graphs=len(graphs), model_objects=count)


SESSION_SINGLE_VALUED = ("sha256", "byteSize", "durationS", "recordCounts", "sessionSource", "authorName",
                         "dateSubmitted", "created", "receiver", "device", "startLatitude", "startLongitude",
                         "inScene", "original", "creator", "wasAttributedTo")
"""Properties a session record has at most once (``services.sessions._triples``)."""

UPLOAD_GRACE_S = 600.0
"""How old an orphan session log must be before a repair removes it. A session upload writes its
log and then its record a few milliseconds later (``services.sessions.create_session``), so a log
without a record for this long belongs to an upload that died."""


def _session_property(name: str) -> str:
    if name in ("dateSubmitted", "created", "creator"):
        return vocab.DCTERMS + name
    return (vocab.PROV if name == "wasAttributedTo" else vocab.CAMPATA) + name


@dataclass
class _Sessions:
    recorded: set[str]
    """The session ids (SHA-256 of the log) the graph holds."""
    duplicates: dict[str, dict[str, list[str]]]
    """id -> property -> its values (lexical forms), for properties with more than one."""
    objects: dict[str, object]
    """lake key under ``sessions/`` -> ObjectInfo."""


def _sessions(platform: Platform) -> _Sessions:
    from campata.services.sessions import SESSIONS_GRAPH

    graph = f"<{SESSIONS_GRAPH}>"
    recorded = {str(r["sha"]) for r in platform.graph.select(
        f"SELECT DISTINCT ?sha WHERE {{ GRAPH {graph} {{ ?s a <{vocab.CAMPATA}Session> ; <{vocab.CAMPATA}sha256> ?sha }} }}")}
    values = " ".join(f"<{_session_property(n)}>" for n in SESSION_SINGLE_VALUED)
    duplicates: dict[str, dict[str, list[str]]] = defaultdict(dict)
    for r in platform.graph.select(
            f"SELECT ?sha ?p (GROUP_CONCAT(?v; separator='\u001f') AS ?vs) WHERE {{"
            f" GRAPH {graph} {{ ?s a <{vocab.CAMPATA}Session> ; <{vocab.CAMPATA}sha256> ?sha ; ?p ?o }}"
            f" VALUES ?p {{ {values} }} BIND(STR(?o) AS ?v) }} GROUP BY ?sha ?p HAVING (COUNT(DISTINCT ?o) > 1)"):
        duplicates[str(r["sha"])][str(r["p"])] = sorted(set(str(r["vs"]).split("\u001f")))
    objects = {info.key: info for info in platform.lake.list("sessions/")}
    return _Sessions(recorded, dict(duplicates), objects)


def _check_sessions(platform: Platform, report: FsckReport) -> None:
    from campata.services.sessions import lake_key

    add = report.problems.append
    ss = _sessions(platform)
    for sha in sorted(ss.recorded):
        if lake_key(sha) not in ss.objects:
            add(Problem("session-without-object", sha, f"{lake_key(sha)} is missing from the lake"))
        for prop, vals in sorted(ss.duplicates.get(sha, {}).items()):
            add(Problem("session-duplicate-value", sha, f"{len(vals)} values of <{prop}>: {', '.join(vals)[:300]}"))
    named = {lake_key(sha) for sha in ss.recorded}
    for key, info in sorted(ss.objects.items()):
        if key not in named:
            age = _age_s(info)
            written = f", written {age:.0f} s ago" if age is not None else ""
            add(Problem("orphan-session-object", key, f"no session record names it{written}"))
    report.checked.update(sessions=len(ss.recorded), session_objects=len(ss.objects))


def _age_s(info) -> float | None:
    from datetime import UTC, datetime

    return (datetime.now(UTC) - info.modified).total_seconds() if info.modified is not None else None


def check(platform: Platform) -> FsckReport:
    """Every mismatch between lake, graph and index (module docstring); changes nothing."""
    report = FsckReport()
    _check_photos(platform, report)
    _check_models(platform, report)
    _check_sessions(platform, report)
    return report


# ---- repairs --------------------------------------------------------------------------------------

def _keep_one_value(platform: Platform, sha: str, graphs: set[str], prop: str, keep: str) -> None:
    """Delete every value of ``prop`` but ``keep`` (lexical forms) of one photo in its graphs."""
    from campata.terms import iri

    img = iri(vocab.image_iri(sha))
    for g in graphs:
        platform.graph.update(
            f"DELETE {{ GRAPH {iri(g)} {{ {img} {iri(prop)} ?o }} }} WHERE {{ GRAPH {iri(g)} {{ {img} {iri(prop)} ?o"
            f" FILTER(STR(?o) != {_string(keep)}) }} }}")


def _string(value: str) -> str:
    from campata.terms import string

    return string(value)


def _rewrite_graph(platform: Platform, rec, original: bytes) -> None:
    """The photo's triples written again from its index record and its original's metadata."""
    from campata.images.reader import read_metadata
    from campata.images.validate import open_jpeg
    from campata.services.images import metadata_literal

    meta = read_metadata(open_jpeg(original, max_bytes=len(original) + 1, max_pixels=10**12))
    urls = {"original": platform.lake.url(rec.original_key), "web": platform.lake.url(rec.web_key),
            "thumbnail": platform.lake.url(rec.thumb_key)}
    author_iri = vocab.user_iri(rec.author) if rec.author else None
    triples = image_graph.image_triples(rec, metadata=metadata_literal(meta), urls=urls, author_iri=author_iri)
    platform.graph.update(image_graph.delete_image_everywhere(rec.sha256) + " ;\n"
                          + image_graph.insert_data(rec.scene_id, triples))


def _remove_photo(platform: Platform, sha: str) -> None:
    from campata.services.images import image_store, lake_keys

    platform.graph.update(image_graph.delete_image_everywhere(sha))
    image_store(platform).delete(sha)
    for key in lake_keys(sha).values():
        platform.lake.delete(key)


def repair(platform: Platform, report: FsckReport, *, upload_grace_s: float = UPLOAD_GRACE_S) -> list[str]:
    """Mend what ``report`` found (module docstring); returns what was done, one line each."""
    from campata.images.validate import make_renditions, open_jpeg
    from campata.services import models as model_service
    from campata.services.image_recovery import recover_ingests
    from campata.services.images import image_store, lake_keys, rebuild_image_index

    done: list[str] = []
    kinds = report.by_kind()
    store = image_store(platform)
    if kinds.get("open-ingest"):
        done.append(f"rolled back {recover_ingests(platform)} interrupted photo ingests")
    # one graph per photo, then one value per property: then the index can be rebuilt from the graph
    for p in kinds.get("image-in-two-graphs", []):
        graphs = sorted(p.detail.split(", "))
        rec = store.get(p.subject)
        keep = image_graph.graph_iri(rec.scene_id) if rec is not None and image_graph.graph_iri(rec.scene_id) in graphs \
            else graphs[0]
        for g in graphs:
            if g != keep:
                platform.graph.update(image_graph.delete_image_everywhere(p.subject, g))
        done.append(f"photo {p.subject[:12]}: kept in {keep} only")
    duplicated: dict[str, list[Problem]] = defaultdict(list)
    for p in kinds.get("image-duplicate-value", []):
        duplicated[p.subject].append(p)
    if duplicated:
        ph = _photos(platform)
        for sha, dups in ph.duplicates.items():
            if sha not in duplicated:
                continue
            rec = ph.indexed.get(sha)
            for prop, vals in dups.items():
                wanted = _index_value(rec, prop) if rec is not None else None
                keep = next((v for v in vals if wanted is not None and _same_value(v, wanted)), min(vals, key=_order))
                _keep_one_value(platform, sha, ph.graphs.get(sha, set()), prop, keep)
                done.append(f"photo {sha[:12]}: one <{prop}> kept ({keep[:40]})")
    for p in kinds.get("image-not-indexed", []):
        if platform.lake.stat(lake_keys(p.subject)["original"]) is not None and rebuild_image_index(platform, [p.subject]):
            done.append(f"photo {p.subject[:12]}: index rows rebuilt from the graph")
        else:
            platform.graph.update(image_graph.delete_image_everywhere(p.subject))
            done.append(f"photo {p.subject[:12]}: removed from the graph (its original is not in the lake)")
    for p in kinds.get("image-not-in-graph", []):
        rec = store.get(p.subject)
        if rec is None:
            continue
        if platform.lake.stat(rec.original_key) is None:
            _remove_photo(platform, p.subject)
            done.append(f"photo {p.subject[:12]}: lost (no original in the lake): record removed")
            continue
        _rewrite_graph(platform, rec, platform.lake.get_bytes(rec.original_key))
        done.append(f"photo {p.subject[:12]}: triples written again from the index")
    for p in kinds.get("image-missing-object", []):
        rec = store.get(p.subject)
        if rec is None:
            continue
        original = platform.lake.get_bytes(rec.original_key)
        renditions = make_renditions(open_jpeg(original, max_bytes=len(original) + 1, max_pixels=10**12))
        for key, body in ((rec.web_key, renditions.web_jpeg), (rec.thumb_key, renditions.thumb_jpeg)):
            if platform.lake.stat(key) is None:
                platform.lake.put_bytes(key, body, "image/jpeg")
        done.append(f"photo {p.subject[:12]}: web copy and thumbnail made again from the original")
    for p in kinds.get("image-without-original", []):
        if store.exists(p.subject):
            _remove_photo(platform, p.subject)
            done.append(f"photo {p.subject[:12]}: lost (no original in the lake): removed")
    for p in kinds.get("orphan-image-object", []):
        sha = p.subject.split("/")[2]
        if not store.exists(sha) and not store.claimed(sha):
            platform.lake.delete(p.subject)
            done.append(f"removed the orphan object {p.subject}")
    for p in kinds.get("orphan-model-graph", []):
        model_id = p.subject[len(vocab.model_iri("")):]
        if platform.index.get_model(model_id, include_hidden=True) is None:
            platform.graph.drop_graph(p.subject)
            done.append(f"dropped the orphan graph {p.subject}")
    for p in kinds.get("model-without-graph", []) + kinds.get("model-stuck", []):
        model = platform.index.get_model(p.subject, include_hidden=True)
        if model is not None:
            model_service._requeue(platform, model)
            done.append(f"model {p.subject}: queued for parsing again")
    for p in kinds.get("orphan-model-object", []):
        platform.lake.delete(p.subject)
        done.append(f"removed the orphan object {p.subject}")
    done += _repair_sessions(platform, kinds, upload_grace_s)
    return done


def _repair_sessions(platform: Platform, kinds: dict[str, list[Problem]], upload_grace_s: float) -> list[str]:
    from campata.services.sessions import SESSIONS_GRAPH, lake_key, session_iri
    from campata.terms import iri

    done: list[str] = []
    graph = iri(SESSIONS_GRAPH)
    for p in kinds.get("session-without-object", []):
        if platform.lake.stat(lake_key(p.subject)) is None:
            platform.graph.update(f"DELETE WHERE {{ GRAPH {graph} {{ {iri(session_iri(p.subject))} ?p ?o }} }}")
            done.append(f"session {p.subject[:12]}: lost (no log in the lake): record removed")
    if kinds.get("session-duplicate-value"):
        ss = _sessions(platform)
        for sha in sorted({p.subject for p in kinds["session-duplicate-value"]}):
            dups = ss.duplicates.get(sha, {})
            author = dups.get(_session_property("authorName"))
            kept_author = min(author) if author else None
            for prop, vals in sorted(dups.items()):
                keep = min(vals, key=_order)
                if kept_author is not None and prop in (_session_property("creator"),
                                                        _session_property("wasAttributedTo")):
                    keep = vocab.user_iri(kept_author) if vocab.user_iri(kept_author) in vals else keep
                subject = iri(session_iri(sha))
                platform.graph.update(
                    f"DELETE {{ GRAPH {graph} {{ {subject} {iri(prop)} ?o }} }} WHERE {{ GRAPH {graph} {{ {subject}"
                    f" {iri(prop)} ?o FILTER(STR(?o) != {_string(keep)}) }} }}")
                done.append(f"session {sha[:12]}: one <{prop}> kept ({keep[:40]})")
    orphans = kinds.get("orphan-session-object", [])
    if orphans:
        recorded = _sessions(platform).recorded
        named = {lake_key(sha) for sha in recorded}
        for p in orphans:
            info = platform.lake.stat(p.subject)
            if info is None or p.subject in named:
                continue
            age = _age_s(info)
            if age is not None and age < upload_grace_s:
                done.append(f"left the session log {p.subject}: written {age:.0f} s ago, an upload may be"
                            f" finishing it (removed by a run after {upload_grace_s:.0f} s)")
                continue
            platform.lake.delete(p.subject)
            done.append(f"removed the orphan session log {p.subject}")
    return done


def _parsed(text: str):
    """A literal's lexical form as a value: an xsd:dateTime as an instant (the store may write
    ``...:28Z`` for ``...:28.000Z``), a number as a float, else the text."""
    from datetime import datetime

    try:
        return datetime.fromisoformat(text.replace("Z", "+00:00"))
    except ValueError:
        pass
    try:
        return float(text)
    except ValueError:
        return text


def _same_value(a: str, b: str) -> bool:
    return a == b or _parsed(a) == _parsed(b)


def _order(text: str) -> tuple:
    """Earliest instant or smallest number first (the value kept when the index holds none)."""
    value = _parsed(text)
    return (0, value.timestamp(), text) if hasattr(value, "timestamp") else (1, 0.0, text)


def _index_value(rec, prop: str) -> str | None:
    """The lexical form the index holds for a single-valued property, where it holds one."""
    local = prop.rsplit("#", 1)[-1].rsplit("/", 1)[-1]
    return {"dateSubmitted": rec.uploaded_at, "title": rec.filename, "byteSize": str(rec.size_bytes),
            "widthPx": str(rec.width_px), "heightPx": str(rec.height_px), "registrationStatus": rec.status,
            "sha256": rec.sha256}.get(local)
