"""The platform index: SQLite (WAL mode) at ``settings.index_path``.

It holds what the API must answer fast and the graph cannot: the catalogue of scenes and models
(mirroring the scene graphs, which stay the source of truth), content hashes for de-duplication,
each model's WGS-84 extent in an SQLite R*Tree for the proximity search, element bounding boxes in
the model frame (read by the image registration), and the background jobs with their progress.
Everything but the jobs is derived data: :func:`campata.services.rebuild.rebuild_index` rebuilds it from
the graph and the lake.

One connection per thread; writes run in ``BEGIN IMMEDIATE`` transactions, so two processes (the
API and a separate parser service) can share the file. The users and tokens tables of
:mod:`campata.auth` live in the same file and are not touched here.
"""

from __future__ import annotations

import json
import sqlite3
import threading
import time
from collections.abc import Iterable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from campata.auth.schema import DEFAULT_ORGANISATION
from campata.index import spatial

SCHEMA = """
CREATE TABLE IF NOT EXISTS scenes (
    id           TEXT PRIMARY KEY,
    name         TEXT NOT NULL,
    name_key     TEXT NOT NULL,         -- casefolded name: unique in its organisation regardless of case
    description  TEXT NOT NULL DEFAULT '',
    created_at   TEXT NOT NULL,
    organisation TEXT NOT NULL,         -- the organisation the scene belongs to (campata.auth)
    UNIQUE (organisation, name_key)
);
CREATE INDEX IF NOT EXISTS scenes_by_organisation ON scenes (organisation);
CREATE TABLE IF NOT EXISTS models (
    id            TEXT PRIMARY KEY,
    scene_id      TEXT NOT NULL,
    name          TEXT NOT NULL,
    filename      TEXT NOT NULL,
    sha256        TEXT NOT NULL,
    size_bytes    INTEGER NOT NULL,
    source_key    TEXT NOT NULL,        -- lake key of the IFC file (content-addressed, may be shared)
    status        TEXT NOT NULL,        -- queued | parsing | ready | not_georeferenced | failed | deleting
    message       TEXT,                 -- why it failed, or why it is not georeferenced
    ifc_schema    TEXT,
    element_count INTEGER,
    triple_count  INTEGER,
    georef_json   TEXT,                 -- the georeference in force (any source)
    explicit_georef_json TEXT,          -- the one given by a person (upload form or PATCH), if any
    min_lat REAL, min_lon REAL, max_lat REAL, max_lon REAL,
    boxes_key     TEXT,                 -- lake key of the element boxes
    warnings_json TEXT NOT NULL DEFAULT '[]',
    job_id        TEXT,
    created_at    TEXT NOT NULL,
    updated_at    TEXT NOT NULL,
    UNIQUE (scene_id, sha256)
);
CREATE INDEX IF NOT EXISTS models_by_scene ON models (scene_id);
CREATE INDEX IF NOT EXISTS models_by_sha256 ON models (sha256);
CREATE VIRTUAL TABLE IF NOT EXISTS model_extents USING rtree (
    id, min_lat, max_lat, min_lon, max_lon, +model_id TEXT
);
-- which R*Tree entries belong to a model (one, or two across the antimeridian): R*Tree auxiliary
-- columns cannot be indexed, so removals go through this table
CREATE TABLE IF NOT EXISTS model_extent_parts (
    rid      INTEGER PRIMARY KEY,
    model_id TEXT NOT NULL
);
CREATE INDEX IF NOT EXISTS model_extent_parts_by_model ON model_extent_parts (model_id);
CREATE TABLE IF NOT EXISTS element_boxes (
    model_id  TEXT NOT NULL,
    global_id TEXT NOT NULL,
    ifc_class TEXT NOT NULL,
    name      TEXT,
    min_x REAL NOT NULL, min_y REAL NOT NULL, min_z REAL NOT NULL,
    max_x REAL NOT NULL, max_y REAL NOT NULL, max_z REAL NOT NULL,
    PRIMARY KEY (model_id, global_id)
) WITHOUT ROWID;
CREATE TABLE IF NOT EXISTS jobs (
    id           TEXT PRIMARY KEY,
    kind         TEXT NOT NULL,
    model_id     TEXT,
    status       TEXT NOT NULL,         -- queued | running | done | failed
    stage        TEXT NOT NULL,
    percent      REAL NOT NULL DEFAULT 0,
    message      TEXT,
    payload_json TEXT NOT NULL DEFAULT '{}',
    attempts     INTEGER NOT NULL DEFAULT 0,
    worker       TEXT,
    heartbeat    REAL,
    created_at   TEXT NOT NULL,
    started_at   TEXT,
    finished_at  TEXT,
    updated_at   TEXT NOT NULL
);
CREATE INDEX IF NOT EXISTS jobs_by_status ON jobs (status, created_at);
"""


def utc_now() -> str:
    return datetime.now(UTC).isoformat(timespec="milliseconds").replace("+00:00", "Z")


class IndexError_(Exception):
    """Base of index errors (named to avoid shadowing the builtin)."""


class DuplicateSceneNameError(IndexError_):
    """A scene of that name exists already (maps to 409)."""


@dataclass(frozen=True)
class SceneRecord:
    id: str
    name: str
    description: str
    created_at: str
    model_count: int = 0
    organisation: str = DEFAULT_ORGANISATION


@dataclass(frozen=True)
class Extent:
    """WGS-84 bounding extent in degrees; ``min_lon > max_lon`` when it crosses the antimeridian."""

    min_lat: float
    min_lon: float
    max_lat: float
    max_lon: float

    def as_tuple(self) -> tuple[float, float, float, float]:
        return (self.min_lat, self.min_lon, self.max_lat, self.max_lon)


@dataclass(frozen=True)
class ModelRecord:
    id: str
    scene_id: str
    name: str
    filename: str
    sha256: str
    size_bytes: int
    source_key: str
    status: str
    created_at: str
    updated_at: str
    message: str | None = None
    ifc_schema: str | None = None
    element_count: int | None = None
    triple_count: int | None = None
    georeference: dict[str, Any] | None = None
    explicit_georeference: dict[str, Any] | None = None
    extent: Extent | None = None
    boxes_key: str | None = None
    warnings: list[str] = field(default_factory=list)
    job_id: str | None = None


@dataclass(frozen=True)
class ModelBrief:
    """What lists of many models show of each (the scenes list): enough to draw its footprint, no
    warnings or job to decode."""

    id: str
    scene_id: str
    name: str
    status: str
    extent: Extent | None
    updated_at: str
    georeference: dict[str, Any] | None = None


@dataclass(frozen=True)
class JobRecord:
    id: str
    kind: str
    model_id: str | None
    status: str
    stage: str
    percent: float
    message: str | None
    payload: dict[str, Any]
    attempts: int
    worker: str | None
    created_at: str
    started_at: str | None
    finished_at: str | None
    updated_at: str

    @property
    def finished(self) -> bool:
        return self.status in ("done", "failed")


@dataclass(frozen=True)
class NearbyModel:
    model: ModelRecord
    distance_m: float


@dataclass(frozen=True)
class ElementBoxes:
    """Element bounding boxes of one model in its model frame (metres), as parallel arrays.

    ``min_xyz`` and ``max_xyz`` are ``(N, 3)`` float64 arrays; row ``i`` belongs to ``global_ids[i]``.
    """

    global_ids: list[str]
    ifc_classes: list[str]
    names: list[str | None]
    min_xyz: np.ndarray
    max_xyz: np.ndarray

    def __len__(self) -> int:
        return len(self.global_ids)


MODEL_COLUMNS = (
    "id, scene_id, name, filename, sha256, size_bytes, source_key, status, message, ifc_schema, "
    "element_count, triple_count, georef_json, explicit_georef_json, min_lat, min_lon, max_lat, max_lon, "
    "boxes_key, warnings_json, job_id, created_at, updated_at"
)
_MODEL_FIELDS = {
    "name", "filename", "status", "message", "ifc_schema", "element_count", "triple_count",
    "georeference", "explicit_georeference", "extent", "boxes_key", "warnings", "job_id", "source_key",
}


def _model_from_row(row: sqlite3.Row) -> ModelRecord:
    extent = None
    if row["min_lat"] is not None:
        extent = Extent(row["min_lat"], row["min_lon"], row["max_lat"], row["max_lon"])
    return ModelRecord(
        id=row["id"], scene_id=row["scene_id"], name=row["name"], filename=row["filename"],
        sha256=row["sha256"], size_bytes=row["size_bytes"], source_key=row["source_key"],
        status=row["status"], message=row["message"], ifc_schema=row["ifc_schema"],
        element_count=row["element_count"], triple_count=row["triple_count"],
        georeference=json.loads(row["georef_json"]) if row["georef_json"] else None,
        explicit_georeference=json.loads(row["explicit_georef_json"]) if row["explicit_georef_json"] else None,
        extent=extent, boxes_key=row["boxes_key"], warnings=json.loads(row["warnings_json"] or "[]"),
        job_id=row["job_id"], created_at=row["created_at"], updated_at=row["updated_at"],
    )


def _job_from_row(row: sqlite3.Row) -> JobRecord:
    return JobRecord(
        id=row["id"], kind=row["kind"], model_id=row["model_id"], status=row["status"], stage=row["stage"],
        percent=row["percent"], message=row["message"], payload=json.loads(row["payload_json"] or "{}"),
        attempts=row["attempts"], worker=row["worker"], created_at=row["created_at"],
        started_at=row["started_at"], finished_at=row["finished_at"], updated_at=row["updated_at"],
    )


HIDDEN_STATUSES = ("deleting",)
"""Models in these states are on their way out: invisible to lists, reads and the proximity search."""


class Index:
    """The SQLite index. Thread-safe: each thread gets its own connection."""

    def __init__(self, path: Path):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._local = threading.local()
        self._connections: list[sqlite3.Connection] = []
        self._lock = threading.Lock()
        self._closed = False
        with self.write() as db:
            _scenes_with_organisations(db)
            for statement in SCHEMA.split(";"):
                if statement.strip():
                    db.execute(statement)

    # ---- connections ---------------------------------------------------------------------------
    def _conn(self) -> sqlite3.Connection:
        conn = getattr(self._local, "conn", None)
        if conn is None:
            if self._closed:
                raise RuntimeError("the index is closed")
            conn = sqlite3.connect(self.path, timeout=30.0, isolation_level=None, check_same_thread=False)
            conn.row_factory = sqlite3.Row
            conn.execute("PRAGMA journal_mode=WAL")
            conn.execute("PRAGMA synchronous=NORMAL")
            conn.execute("PRAGMA busy_timeout=30000")
            self._local.conn = conn
            with self._lock:
                self._connections.append(conn)
        return conn

    @contextmanager
    def write(self) -> Iterator[sqlite3.Connection]:
        """A write transaction (``BEGIN IMMEDIATE``): committed on exit, rolled back on error."""
        conn = self._conn()
        conn.execute("BEGIN IMMEDIATE")
        try:
            yield conn
        except BaseException:
            conn.execute("ROLLBACK")
            raise
        else:
            conn.execute("COMMIT")

    def read(self) -> sqlite3.Connection:
        return self._conn()

    def close(self) -> None:
        self._closed = True
        with self._lock:
            for conn in self._connections:
                try:
                    conn.close()
                except sqlite3.ProgrammingError:
                    pass
            self._connections.clear()
        self._local = threading.local()

    def ping(self) -> None:
        self.read().execute("SELECT 1").fetchone()

    # ---- scenes --------------------------------------------------------------------------------
    def insert_scene(self, scene: SceneRecord) -> None:
        try:
            with self.write() as db:
                db.execute(
                    "INSERT INTO scenes (id, name, name_key, description, created_at, organisation)"
                    " VALUES (?, ?, ?, ?, ?, ?)",
                    (scene.id, scene.name, scene.name.casefold(), scene.description, scene.created_at,
                     scene.organisation),
                )
        except sqlite3.IntegrityError as e:
            raise DuplicateSceneNameError(f"a scene named {scene.name!r} exists already") from e

    def delete_scene(self, scene_id: str) -> None:
        with self.write() as db:
            db.execute("DELETE FROM scenes WHERE id = ?", (scene_id,))

    def get_scene(self, scene_id: str) -> SceneRecord | None:
        row = self.read().execute(
            "SELECT s.*, (SELECT COUNT(*) FROM models m WHERE m.scene_id = s.id AND m.status != 'deleting')"
            " AS model_count FROM scenes s WHERE s.id = ?",
            (scene_id,),
        ).fetchone()
        return _scene_from_row(row) if row else None

    def find_scene_by_name(self, name: str, organisation: str = DEFAULT_ORGANISATION) -> SceneRecord | None:
        """The scene of that name (regardless of case) in ``organisation``, or None."""
        row = self.read().execute(
            "SELECT s.*, (SELECT COUNT(*) FROM models m WHERE m.scene_id = s.id AND m.status != 'deleting')"
            " AS model_count FROM scenes s WHERE s.organisation = ? AND s.name_key = ?",
            (organisation, name.casefold()),
        ).fetchone()
        return _scene_from_row(row) if row else None

    def list_scenes(self, organisations: Iterable[str] | None = None) -> list[SceneRecord]:
        """Every scene, oldest first; only those of ``organisations`` when given."""
        sql = ("SELECT s.*, (SELECT COUNT(*) FROM models m WHERE m.scene_id = s.id AND m.status != 'deleting')"
               " AS model_count FROM scenes s")
        args: tuple[str, ...] = ()
        if organisations is not None:
            args = tuple(organisations)
            sql += f" WHERE s.organisation IN ({','.join('?' * len(args))})"
        rows = self.read().execute(sql + " ORDER BY s.created_at, s.name", args).fetchall()
        return [_scene_from_row(r) for r in rows]

    def scene_count(self, organisation: str | None = None) -> int:
        if organisation is None:
            return self.read().execute("SELECT COUNT(*) FROM scenes").fetchone()[0]
        return self.read().execute("SELECT COUNT(*) FROM scenes WHERE organisation = ?", (organisation,)).fetchone()[0]

    def scene_organisations(self) -> dict[str, str]:
        """Scene id -> its organisation, for every scene."""
        return dict(self.read().execute("SELECT id, organisation FROM scenes").fetchall())

    # ---- models --------------------------------------------------------------------------------
    def claim_model(self, model: ModelRecord) -> ModelRecord | None:
        """Insert a new model unless the scene already holds one with the same SHA-256.

        Returns None when inserted, else the existing model. The UNIQUE (scene_id, sha256)
        constraint decides races between identical concurrent uploads: exactly one wins.
        """
        try:
            with self.write() as db:
                db.execute(
                    "INSERT INTO models (id, scene_id, name, filename, sha256, size_bytes, source_key, status,"
                    " explicit_georef_json, job_id, created_at, updated_at) VALUES (?,?,?,?,?,?,?,?,?,?,?,?)",
                    (
                        model.id, model.scene_id, model.name, model.filename, model.sha256, model.size_bytes,
                        model.source_key, model.status,
                        json.dumps(model.explicit_georeference) if model.explicit_georeference else None,
                        model.job_id, model.created_at, model.updated_at,
                    ),
                )
            return None
        except sqlite3.IntegrityError:
            row = self.read().execute(
                f"SELECT {MODEL_COLUMNS} FROM models WHERE scene_id = ? AND sha256 = ?",
                (model.scene_id, model.sha256),
            ).fetchone()
            if row is None:  # the winner rolled back in the meantime: try again
                return self.claim_model(model)
            return _model_from_row(row)

    def put_models(self, models: Iterable[ModelRecord]) -> int:
        """Insert or replace many model rows in one transaction (rebuilds, benchmarks)."""
        n = 0
        with self.write() as db:
            for model in models:
                _write_model(db, model)
                _sync_extent(db, model.id)
                n += 1
        return n

    def put_model(self, model: ModelRecord) -> None:
        """Insert or replace a model row with every column (used by the rebuild)."""
        with self.write() as db:
            _write_model(db, model)
            _sync_extent(db, model.id)

    def update_model(self, model_id: str, **changes: Any) -> ModelRecord:
        """Change some columns of a model (and its R*Tree entry when ``extent`` changes)."""
        unknown = set(changes) - _MODEL_FIELDS
        if unknown:
            raise TypeError(f"unknown model fields: {sorted(unknown)}")
        sets: list[str] = []
        values: list[Any] = []
        for key, value in changes.items():
            if key == "georeference":
                sets.append("georef_json = ?")
                values.append(json.dumps(value) if value is not None else None)
            elif key == "explicit_georeference":
                sets.append("explicit_georef_json = ?")
                values.append(json.dumps(value) if value is not None else None)
            elif key == "warnings":
                sets.append("warnings_json = ?")
                values.append(json.dumps(list(value)))
            elif key == "extent":
                ext = value.as_tuple() if value is not None else (None, None, None, None)
                sets.extend(["min_lat = ?", "min_lon = ?", "max_lat = ?", "max_lon = ?"])
                values.extend(ext)
            else:
                sets.append(f"{key} = ?")
                values.append(value)
        sets.append("updated_at = ?")
        values.append(utc_now())
        with self.write() as db:
            db.execute(f"UPDATE models SET {', '.join(sets)} WHERE id = ?", (*values, model_id))
            _sync_extent(db, model_id)
        model = self.get_model(model_id, include_hidden=True)
        if model is None:
            raise KeyError(model_id)
        return model

    def get_model(self, model_id: str, *, include_hidden: bool = False) -> ModelRecord | None:
        row = self.read().execute(f"SELECT {MODEL_COLUMNS} FROM models WHERE id = ?", (model_id,)).fetchone()
        if row is None or (not include_hidden and row["status"] in HIDDEN_STATUSES):
            return None
        return _model_from_row(row)

    def list_models(self, scene_id: str | None = None, *, include_hidden: bool = False) -> list[ModelRecord]:
        sql = f"SELECT {MODEL_COLUMNS} FROM models"
        where, args = [], []
        if scene_id is not None:
            where.append("scene_id = ?")
            args.append(scene_id)
        if not include_hidden:
            where.append("status != 'deleting'")
        if where:
            sql += " WHERE " + " AND ".join(where)
        rows = self.read().execute(sql + " ORDER BY created_at, id", args).fetchall()
        return [_model_from_row(r) for r in rows]

    def list_model_briefs(self, scene_id: str | None = None) -> list[ModelBrief]:
        """The visible models (of one scene, or all), oldest first, in brief."""
        sql = ("SELECT id, scene_id, name, status, min_lat, min_lon, max_lat, max_lon, updated_at, georef_json"
               " FROM models WHERE status != 'deleting'")
        args: list[str] = []
        if scene_id is not None:
            sql += " AND scene_id = ?"
            args.append(scene_id)
        rows = self.read().execute(sql + " ORDER BY created_at, id", args).fetchall()
        return [ModelBrief(r[0], r[1], r[2], r[3], Extent(r[4], r[5], r[6], r[7]) if r[4] is not None else None, r[8],
                           json.loads(r[9]) if r[9] else None)
                for r in rows]

    def models_with_status(self, status: str) -> list[ModelRecord]:
        rows = self.read().execute(f"SELECT {MODEL_COLUMNS} FROM models WHERE status = ?", (status,)).fetchall()
        return [_model_from_row(r) for r in rows]

    def source_key_references(self, source_key: str, *, excluding: str | None = None) -> int:
        """How many models (other than ``excluding``) use this lake object as their IFC file."""
        return self.read().execute(
            "SELECT COUNT(*) FROM models WHERE source_key = ? AND id != ?", (source_key, excluding or "")
        ).fetchone()[0]

    def delete_model(self, model_id: str) -> None:
        """Remove a model's row, its R*Tree entry and its element boxes (one transaction)."""
        with self.write() as db:
            db.execute("DELETE FROM element_boxes WHERE model_id = ?", (model_id,))
            _write_extent(db, model_id, None)
            db.execute("DELETE FROM models WHERE id = ?", (model_id,))

    # ---- element boxes ---------------------------------------------------------------------
    def replace_element_boxes(self, model_id: str, boxes: Iterable[Any]) -> int:
        """Replace a model's element boxes. Each box has ``global_id, ifc_class, name, min_xyz,
        max_xyz`` (attributes or mapping keys). Duplicate GlobalIds keep the first box."""
        rows = []
        for b in boxes:
            get = b.get if isinstance(b, dict) else (lambda k, _b=b: getattr(_b, k))
            lo, hi = get("min_xyz"), get("max_xyz")
            rows.append((model_id, get("global_id"), get("ifc_class"), get("name"),
                         float(lo[0]), float(lo[1]), float(lo[2]), float(hi[0]), float(hi[1]), float(hi[2])))
        with self.write() as db:
            db.execute("DELETE FROM element_boxes WHERE model_id = ?", (model_id,))
            db.executemany("INSERT OR IGNORE INTO element_boxes VALUES (?,?,?,?,?,?,?,?,?,?)", rows)
            return db.execute("SELECT COUNT(*) FROM element_boxes WHERE model_id = ?", (model_id,)).fetchone()[0]

    def delete_element_boxes(self, model_id: str) -> None:
        with self.write() as db:
            db.execute("DELETE FROM element_boxes WHERE model_id = ?", (model_id,))

    def element_boxes(self, model_id: str) -> ElementBoxes:
        """Element boxes of one model in the model frame (metres), ordered by GlobalId."""
        rows = self.read().execute(
            "SELECT global_id, ifc_class, name, min_x, min_y, min_z, max_x, max_y, max_z"
            " FROM element_boxes WHERE model_id = ? ORDER BY global_id",
            (model_id,),
        ).fetchall()
        coords = np.array([tuple(r)[3:] for r in rows], dtype=np.float64).reshape(-1, 6)
        return ElementBoxes(
            global_ids=[r[0] for r in rows], ifc_classes=[r[1] for r in rows], names=[r[2] for r in rows],
            min_xyz=coords[:, :3].copy(), max_xyz=coords[:, 3:].copy(),
        )

    def model_plan_boxes(self, model_ids: Sequence[str]) -> dict[str, tuple[float, float, float, float]]:
        """Per model with element boxes: ``(min_x, min_y, max_x, max_y)`` of all of them in the model
        frame (metres), one grouped query per 500 models."""
        out: dict[str, tuple[float, float, float, float]] = {}
        ids = list(model_ids)
        for i in range(0, len(ids), 500):
            chunk = ids[i:i + 500]
            rows = self.read().execute(
                "SELECT model_id, MIN(min_x), MIN(min_y), MAX(max_x), MAX(max_y) FROM element_boxes"
                f" WHERE model_id IN ({','.join('?' * len(chunk))}) GROUP BY model_id", chunk,
            ).fetchall()
            out.update({r[0]: (r[1], r[2], r[3], r[4]) for r in rows})
        return out

    def element_box(self, model_id: str, global_id: str) -> tuple[tuple[float, float, float], tuple[float, float, float]] | None:
        """(min xyz, max xyz) of one element in the model frame (metres), or None when it has no box."""
        row = self.read().execute(
            "SELECT min_x, min_y, min_z, max_x, max_y, max_z FROM element_boxes WHERE model_id = ? AND global_id = ?",
            (model_id, global_id),
        ).fetchone()
        if row is None:
            return None
        return (row[0], row[1], row[2]), (row[3], row[4], row[5])

    def model_georeference(self, model_id: str):
        """The georeference in force for a model as a :class:`campata.ifc.georef.Georeference`
        (explicit metadata, map conversion or site reference: see its ``source``), or None when the
        model is unknown or not georeferenced. ``ModelRecord.georeference`` holds the same as a dict."""
        model = self.get_model(model_id)
        if model is None or not model.georeference:
            return None
        from campata.ifc.georef import georef_from_dict

        return georef_from_dict(model.georeference)

    # ---- proximity -------------------------------------------------------------------------
    def models_near(self, lat_deg: float, lon_deg: float, radius_m: float = 200.0,
                    *, limit: int | None = None) -> list[NearbyModel]:
        """Models whose WGS-84 extent lies within ``radius_m`` of the point, nearest first, with the
        geodesic distance from the point to the extent (0 inside). The R*Tree gives candidates
        (:func:`spatial.candidate_boxes`); exact distances decide."""
        boxes = spatial.candidate_boxes(lat_deg, lon_deg, radius_m)
        db = self.read()
        ids: set[str] = set()
        for min_lat, max_lat, min_lon, max_lon in boxes:
            for (mid,) in db.execute(
                "SELECT model_id FROM model_extents WHERE max_lat >= ? AND min_lat <= ? AND max_lon >= ?"
                " AND min_lon <= ?",
                (min_lat, max_lat, min_lon, max_lon),
            ):
                ids.add(mid)
        if not ids:
            return []
        placeholders = ",".join("?" * len(ids))
        rows = db.execute(
            f"SELECT {MODEL_COLUMNS} FROM models WHERE id IN ({placeholders}) AND status != 'deleting'"
            " AND min_lat IS NOT NULL",
            tuple(ids),
        ).fetchall()
        if not rows:
            return []
        extents = np.array([(r["min_lat"], r["min_lon"], r["max_lat"], r["max_lon"]) for r in rows])
        distances = spatial.distances_to_extents(lat_deg, lon_deg, extents)
        order = np.argsort(distances, kind="stable")
        out = [NearbyModel(_model_from_row(rows[i]), float(distances[i])) for i in order if distances[i] <= radius_m]
        return out[:limit] if limit is not None else out

    # ---- jobs ------------------------------------------------------------------------------
    def insert_job(self, job: JobRecord) -> None:
        with self.write() as db:
            db.execute(
                "INSERT INTO jobs (id, kind, model_id, status, stage, percent, message, payload_json, attempts,"
                " created_at, updated_at) VALUES (?,?,?,?,?,?,?,?,?,?,?)",
                (job.id, job.kind, job.model_id, job.status, job.stage, job.percent, job.message,
                 json.dumps(job.payload), job.attempts, job.created_at, job.updated_at),
            )

    def get_job(self, job_id: str) -> JobRecord | None:
        row = self.read().execute("SELECT * FROM jobs WHERE id = ?", (job_id,)).fetchone()
        return _job_from_row(row) if row else None

    def claim_job(self, worker: str, kinds: Sequence[str]) -> JobRecord | None:
        """Atomically move the oldest queued job of these kinds to ``running`` for this worker."""
        marks = ",".join("?" * len(kinds))
        now = utc_now()
        with self.write() as db:
            row = db.execute(
                f"SELECT id FROM jobs WHERE status = 'queued' AND kind IN ({marks}) ORDER BY created_at LIMIT 1",
                tuple(kinds),
            ).fetchone()
            if row is None:
                return None
            db.execute(
                "UPDATE jobs SET status = 'running', worker = ?, heartbeat = ?, attempts = attempts + 1,"
                " started_at = COALESCE(started_at, ?), updated_at = ? WHERE id = ?",
                (worker, time.time(), now, now, row["id"]),
            )
        return self.get_job(row["id"])

    def update_job(self, job_id: str, **changes: Any) -> None:
        allowed = {"status", "stage", "percent", "message", "worker", "finished_at", "payload"}
        unknown = set(changes) - allowed
        if unknown:
            raise TypeError(f"unknown job fields: {sorted(unknown)}")
        sets, values = [], []
        for key, value in changes.items():
            if key == "payload":
                sets.append("payload_json = ?")
                values.append(json.dumps(value))
            else:
                sets.append(f"{key} = ?")
                values.append(value)
        sets += ["updated_at = ?", "heartbeat = ?"]
        values += [utc_now(), time.time()]
        with self.write() as db:
            db.execute(f"UPDATE jobs SET {', '.join(sets)} WHERE id = ?", (*values, job_id))

    def stale_running_jobs(self, *, older_than_s: float, dead_workers: Sequence[str] = ()) -> list[JobRecord]:
        """Running jobs whose worker stopped reporting for ``older_than_s`` or is known dead."""
        rows = self.read().execute("SELECT * FROM jobs WHERE status = 'running'").fetchall()
        cutoff = time.time() - older_than_s
        return [
            _job_from_row(r) for r in rows
            if (r["heartbeat"] or 0) < cutoff or r["worker"] in dead_workers
        ]

    def requeue_job(self, job_id: str, message: str) -> None:
        with self.write() as db:
            db.execute(
                "UPDATE jobs SET status = 'queued', worker = NULL, stage = 'queued', percent = 0, message = ?,"
                " updated_at = ? WHERE id = ?",
                (message, utc_now(), job_id),
            )

    def job_counts(self) -> dict[str, int]:
        rows = self.read().execute("SELECT status, COUNT(*) FROM jobs GROUP BY status").fetchall()
        return {r[0]: r[1] for r in rows}

    # ---- rebuild support -------------------------------------------------------------------
    def clear_derived(self) -> None:
        """Empty every derived table (scenes, models, extents, boxes); jobs are kept."""
        with self.write() as db:
            for table in ("element_boxes", "model_extents", "model_extent_parts", "models", "scenes"):
                db.execute(f"DELETE FROM {table}")


def _scene_from_row(row: sqlite3.Row) -> SceneRecord:
    return SceneRecord(id=row["id"], name=row["name"], description=row["description"],
                       created_at=row["created_at"], model_count=row["model_count"],
                       organisation=row["organisation"])


def _scenes_with_organisations(db: sqlite3.Connection) -> None:
    """A ``scenes`` table made before organisations (names unique platform-wide, no organisation
    column) is copied into the current shape, every scene in the default organisation."""
    columns = {row[1] for row in db.execute("PRAGMA table_info(scenes)")}
    if not columns or "organisation" in columns:
        return
    db.execute("ALTER TABLE scenes RENAME TO scenes_before_organisations")
    db.execute(SCHEMA[SCHEMA.index("CREATE TABLE IF NOT EXISTS scenes"):SCHEMA.index(");") + 2])
    db.execute(
        "INSERT INTO scenes (id, name, name_key, description, created_at, organisation)"
        " SELECT id, name, name_key, description, created_at, ? FROM scenes_before_organisations",
        (DEFAULT_ORGANISATION,))
    db.execute("DROP TABLE scenes_before_organisations")


def _write_model(db: sqlite3.Connection, m: ModelRecord) -> None:
    ext = m.extent.as_tuple() if m.extent else (None, None, None, None)
    db.execute(
        f"INSERT OR REPLACE INTO models ({MODEL_COLUMNS}) VALUES ({','.join('?' * 23)})",
        (
            m.id, m.scene_id, m.name, m.filename, m.sha256, m.size_bytes, m.source_key, m.status, m.message,
            m.ifc_schema, m.element_count, m.triple_count,
            json.dumps(m.georeference) if m.georeference else None,
            json.dumps(m.explicit_georeference) if m.explicit_georeference else None,
            *ext, m.boxes_key, json.dumps(m.warnings), m.job_id, m.created_at, m.updated_at,
        ),
    )


def _sync_extent(db: sqlite3.Connection, model_id: str) -> None:
    """Make the R*Tree entry of a model agree with its row: present only for a visible model with an extent."""
    row = db.execute("SELECT status, min_lat, min_lon, max_lat, max_lon FROM models WHERE id = ?",
                     (model_id,)).fetchone()
    if row is None or row[0] in HIDDEN_STATUSES or row[1] is None:
        _write_extent(db, model_id, None)
    else:
        _write_extent(db, model_id, Extent(row[1], row[2], row[3], row[4]))


def _write_extent(db: sqlite3.Connection, model_id: str, extent: Extent | None) -> None:
    db.execute("DELETE FROM model_extents WHERE id IN (SELECT rid FROM model_extent_parts WHERE model_id = ?)",
               (model_id,))
    db.execute("DELETE FROM model_extent_parts WHERE model_id = ?", (model_id,))
    if extent is None:
        return
    for min_lat, max_lat, min_lon, max_lon in spatial.extent_boxes(*extent.as_tuple()):
        rid = db.execute("INSERT INTO model_extent_parts (model_id) VALUES (?)", (model_id,)).lastrowid
        db.execute(
            "INSERT INTO model_extents (id, min_lat, max_lat, min_lon, max_lon, model_id) VALUES (?,?,?,?,?,?)",
            (rid, min_lat, max_lat, min_lon, max_lon, model_id),
        )


def open_index(path: Path) -> Index:
    return Index(path)
