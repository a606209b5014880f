"""The images' tables in the platform index (SQLite at ``settings.index_path``).

Derived data for fast queries (by scene, element, time range, bounding box); the scene graphs hold
the same facts as the record of truth. ``image_claims`` serialises concurrent ingests of the same
bytes across threads and processes and is each ingest's write-ahead intent (:class:`IngestIntent`:
which process writes the photo to which graph), so a photo half-written by a process that died is
found and rolled back (:mod:`campata.services.image_recovery`); ``image_orphans`` remembers lake objects a failed ingest could
not remove (the lake was down), so a later ingest removes them. A photo in the platform-wide inbox
(no scene yet) has ``scene_id`` NULL.
"""

from __future__ import annotations

import json
import sqlite3
import time
from collections.abc import Callable, Collection, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

from campata.index.store import Index
from campata.owners import owner_alive, owner_token

SCHEMA = """
CREATE TABLE IF NOT EXISTS images (
    sha256        TEXT PRIMARY KEY,
    scene_id      TEXT,                   -- NULL: in the platform-wide inbox
    status        TEXT NOT NULL,          -- registered | unregistered
    problem       TEXT,                   -- why unregistered
    filename      TEXT NOT NULL,
    size_bytes    INTEGER NOT NULL,
    width_px      INTEGER NOT NULL,
    height_px     INTEGER NOT NULL,
    captured_at   TEXT,                   -- ISO 8601 as the file states it (UTC when it says so)
    captured_epoch REAL,                  -- seconds since 1970, NULL for a local time of unknown zone
    uploaded_at   TEXT NOT NULL,
    author        TEXT,
    lat REAL, lon REAL, alt REAL,
    pose_json      TEXT,
    intrinsics_json TEXT NOT NULL,
    placement_json TEXT,
    original_key  TEXT NOT NULL,
    web_key       TEXT NOT NULL,
    thumb_key     TEXT NOT NULL
);
CREATE INDEX IF NOT EXISTS images_by_scene ON images (scene_id, captured_epoch);
CREATE INDEX IF NOT EXISTS images_by_time ON images (captured_epoch);
CREATE INDEX IF NOT EXISTS images_by_scene_status ON images (scene_id, status, captured_epoch);  -- covers the scenes list's counts
CREATE INDEX IF NOT EXISTS images_by_lat ON images (lat, lon);
CREATE TABLE IF NOT EXISTS image_depicts (
    sha256     TEXT NOT NULL,
    model_id   TEXT NOT NULL,
    global_id  TEXT NOT NULL,
    ifc_class  TEXT,
    name       TEXT,
    score      REAL NOT NULL,
    coverage   REAL NOT NULL,
    visibility REAL NOT NULL,
    distance_m REAL NOT NULL,
    PRIMARY KEY (sha256, model_id, global_id)
) WITHOUT ROWID;
CREATE INDEX IF NOT EXISTS image_depicts_by_element ON image_depicts (global_id);
CREATE INDEX IF NOT EXISTS image_depicts_by_model ON image_depicts (model_id);
CREATE TABLE IF NOT EXISTS image_claims (
    sha256     TEXT PRIMARY KEY,
    claimed_at REAL NOT NULL,
    owner      TEXT,                      -- campata.owners.owner_token of the ingesting process
    graph      TEXT                       -- the named graph the ingest writes to (the intent)
);
CREATE TABLE IF NOT EXISTS image_orphans (
    key      TEXT PRIMARY KEY,
    sha256   TEXT NOT NULL,
    noted_at REAL NOT NULL
);
"""

CLAIM_STALE_S = 300.0
"""A claim of a process on another host (whose life this host cannot check) older than this is
taken as abandoned; a claim of a dead process of this host is taken over at once."""


@dataclass(frozen=True)
class IngestIntent:
    """An ingest in progress, written before its first store write: the photo ``sha256`` is being
    written to the lake (its content-addressed keys) and to the named graph ``graph`` by the process
    ``owner``. It goes in the same transaction as the photo's index rows; one still open after its
    owner died marks a half-written photo that recovery must roll back."""

    sha256: str
    owner: str | None
    """None: left by an older version, or by a recovery that could not finish (treated as dead)."""
    graph: str | None
    """None: not recorded (an older version): recovery looks for the photo in every graph."""
    claimed_at: float


def _abandoned(owner: str | None, claimed_at: float, now: float) -> bool:
    """Whether a claim's owner is gone: dead on this host, absent, or silent too long elsewhere."""
    if owner is None:
        return True
    alive = owner_alive(owner)
    return (now - claimed_at > CLAIM_STALE_S) if alive is None else not alive


@dataclass(frozen=True)
class Depicted:
    model_id: str
    global_id: str
    ifc_class: str | None
    name: str | None
    score: float
    coverage: float
    visibility: float
    distance_m: float


@dataclass(frozen=True)
class ImageRecord:
    sha256: str
    scene_id: str | None
    """None while the photo waits in the platform-wide inbox."""
    status: str
    problem: str | None
    filename: str
    size_bytes: int
    width_px: int
    height_px: int
    captured_at: str | None
    captured_epoch: float | None
    uploaded_at: str
    author: str | None
    lat: float | None
    lon: float | None
    alt: float | None
    pose: dict | None
    intrinsics: dict
    placement: dict | None
    original_key: str
    web_key: str
    thumb_key: str
    depicts: list[Depicted] = field(default_factory=list)


@dataclass(frozen=True)
class PhotoStats:
    """The photos of one scene, summed up."""

    count: int
    registered: int
    first_epoch: float | None
    """Earliest capture time, seconds since 1970 (None when no photo states one)."""
    latest_epoch: float | None


_COLUMNS = (
    "sha256, scene_id, status, problem, filename, size_bytes, width_px, height_px, captured_at, captured_epoch, "
    "uploaded_at, author, lat, lon, alt, pose_json, intrinsics_json, placement_json, original_key, web_key, thumb_key"
)


def _loads(text: str | None) -> Any:
    return None if text is None else json.loads(text)


def _record(row: sqlite3.Row, depicts: list[Depicted], *, placement: bool = True) -> ImageRecord:
    return ImageRecord(
        sha256=row["sha256"], scene_id=row["scene_id"], status=row["status"], problem=row["problem"],
        filename=row["filename"], size_bytes=row["size_bytes"], width_px=row["width_px"],
        height_px=row["height_px"], captured_at=row["captured_at"], captured_epoch=row["captured_epoch"],
        uploaded_at=row["uploaded_at"], author=row["author"], lat=row["lat"], lon=row["lon"], alt=row["alt"],
        pose=_loads(row["pose_json"]), intrinsics=_loads(row["intrinsics_json"]),
        placement=_loads(row["placement_json"]) if placement else None, original_key=row["original_key"],
        web_key=row["web_key"],
        thumb_key=row["thumb_key"], depicts=depicts,
    )


class ClaimTimeoutError(Exception):
    """Another ingest of the same bytes holds the claim for too long (retryable)."""


class ImageStore:
    """Access to the images' tables through the platform's :class:`~campata.index.Index` connections."""

    def __init__(self, index: Index):
        self.index = index
        # An autocommit connection: each CREATE ... IF NOT EXISTS commits on its own.
        db = index.read()
        db.executescript(SCHEMA)
        if any(r[1] == "scene_id" and r[3] for r in db.execute("PRAGMA table_info(images)")):
            self._allow_inbox_rows()
        claim_columns = {r[1] for r in db.execute("PRAGMA table_info(image_claims)")}
        for column in ("owner", "graph"):
            if column not in claim_columns:  # claims of an older version: no owner, so taken as dead
                db.execute(f"ALTER TABLE image_claims ADD COLUMN {column} TEXT")

    def _allow_inbox_rows(self) -> None:
        """Tables created before the inbox had ``scene_id NOT NULL``: copy them into the current
        schema (SQLite cannot drop a NOT NULL constraint in place), in one transaction."""
        with self.index.write() as db:
            db.execute("ALTER TABLE images RENAME TO images_before_inbox")
            db.execute("DROP INDEX IF EXISTS images_by_scene")
            db.execute("DROP INDEX IF EXISTS images_by_time")
            db.execute("DROP INDEX IF EXISTS images_by_lat")
            db.execute("DROP INDEX IF EXISTS images_by_scene_status")
            for statement in SCHEMA.split(";"):
                if "images (" in statement or "ON images" in statement:
                    db.execute(statement)
            db.execute(f"INSERT INTO images ({_COLUMNS}) SELECT {_COLUMNS} FROM images_before_inbox")
            db.execute("DROP TABLE images_before_inbox")

    # ---- records -------------------------------------------------------------------------------
    def get(self, sha256: str) -> ImageRecord | None:
        db = self.index.read()
        row = db.execute(f"SELECT {_COLUMNS} FROM images WHERE sha256 = ?", (sha256,)).fetchone()
        if row is None:
            return None
        return _record(row, self.depicts(sha256))

    def exists(self, sha256: str) -> bool:
        return self.index.read().execute("SELECT 1 FROM images WHERE sha256 = ?", (sha256,)).fetchone() is not None

    def depicts(self, sha256: str) -> list[Depicted]:
        rows = self.index.read().execute(
            "SELECT model_id, global_id, ifc_class, name, score, coverage, visibility, distance_m"
            " FROM image_depicts WHERE sha256 = ? ORDER BY score DESC, distance_m", (sha256,)
        ).fetchall()
        return [Depicted(*tuple(r)) for r in rows]

    def insert(self, rec: ImageRecord) -> None:
        """One transaction: the image row, its element links, and the release of its claim."""
        with self.index.write() as db:
            db.execute(
                f"INSERT INTO images ({_COLUMNS}) VALUES ({','.join('?' * 21)})",
                (
                    rec.sha256, rec.scene_id, rec.status, rec.problem, rec.filename, rec.size_bytes,
                    rec.width_px, rec.height_px, rec.captured_at, rec.captured_epoch, rec.uploaded_at,
                    rec.author, rec.lat, rec.lon, rec.alt,
                    None if rec.pose is None else json.dumps(rec.pose),
                    json.dumps(rec.intrinsics),
                    None if rec.placement is None else json.dumps(rec.placement),
                    rec.original_key, rec.web_key, rec.thumb_key,
                ),
            )
            db.executemany(
                "INSERT INTO image_depicts VALUES (?,?,?,?,?,?,?,?,?)",
                [(rec.sha256, d.model_id, d.global_id, d.ifc_class, d.name, d.score, d.coverage, d.visibility,
                  d.distance_m) for d in rec.depicts],
            )
            db.execute("DELETE FROM image_claims WHERE sha256 = ?", (rec.sha256,))
            # Objects a failed earlier attempt left under the same keys are this image's now.
            db.execute("DELETE FROM image_orphans WHERE sha256 = ?", (rec.sha256,))

    def delete(self, sha256: str) -> None:
        with self.index.write() as db:
            db.execute("DELETE FROM image_depicts WHERE sha256 = ?", (sha256,))
            db.execute("DELETE FROM images WHERE sha256 = ?", (sha256,))

    def move(self, rec: ImageRecord) -> None:
        """One transaction: the photo's scene, status, placement and element links replaced by
        those of ``rec`` (the same photo in another scene, or in the inbox)."""
        with self.index.write() as db:
            changed = db.execute(
                "UPDATE images SET scene_id = ?, status = ?, problem = ?, placement_json = ? WHERE sha256 = ?",
                (rec.scene_id, rec.status, rec.problem,
                 None if rec.placement is None else json.dumps(rec.placement), rec.sha256),
            ).rowcount
            if changed != 1:
                raise LookupError(f"no image {rec.sha256} in the index")
            db.execute("DELETE FROM image_depicts WHERE sha256 = ?", (rec.sha256,))
            db.executemany(
                "INSERT INTO image_depicts VALUES (?,?,?,?,?,?,?,?,?)",
                [(rec.sha256, d.model_id, d.global_id, d.ifc_class, d.name, d.score, d.coverage, d.visibility,
                  d.distance_m) for d in rec.depicts],
            )

    def query(
        self,
        *,
        scene_id: str | None = None,
        inbox: bool | None = None,
        global_id: str | None = None,
        model_id: str | None = None,
        time_from_epoch: float | None = None,
        time_to_epoch: float | None = None,
        bbox: tuple[float, float, float, float] | None = None,
        status: str | None = None,
        limit: int = 100,
        offset: int = 0,
        oldest_first: bool = False,
        organisations: Collection[str] | None = None,
        inbox_author: str | None = None,
        placement: bool = True,
    ) -> tuple[list[ImageRecord], int]:
        """Records matching every given filter, newest capture first (``oldest_first``: oldest
        first; photos without a capture time last either way), and the total count.
        ``bbox`` is (min_lon, min_lat, max_lon, max_lat) in degrees; ``inbox`` True keeps the photos
        of the inbox only (no scene), False those in a scene only; ``global_id`` and ``model_id`` keep
        the photos linked to that element (of that model) or to any element of that model.
        ``organisations`` keeps the photos of those organisations' scenes, and those of the inbox
        uploaded by ``inbox_author`` or by a member of one of them (what a user who is not a
        platform admin may read; the memberships are :mod:`campata.auth`'s, in the same database).
        ``placement=False`` leaves each record's placement (its largest JSON) unread: None."""
        where, args = [], []
        if organisations is not None:
            marks = ",".join("?" * len(organisations))
            where.append(f"(i.scene_id IN (SELECT id FROM scenes WHERE organisation IN ({marks}))"
                         " OR (i.scene_id IS NULL AND (i.author = ? OR i.author IN (SELECT u.name FROM auth_users u"
                         f" JOIN auth_memberships m ON m.user_id = u.id WHERE m.organisation_id IN ({marks})))))")
            args += [*organisations, inbox_author, *organisations]
        if scene_id is not None:
            where.append("i.scene_id = ?")
            args.append(scene_id)
        if inbox is not None:
            where.append("i.scene_id IS NULL" if inbox else "i.scene_id IS NOT NULL")
        if global_id is not None and model_id is not None:
            where.append("i.sha256 IN (SELECT sha256 FROM image_depicts WHERE global_id = ? AND model_id = ?)")
            args += [global_id, model_id]
        elif global_id is not None:
            where.append("i.sha256 IN (SELECT sha256 FROM image_depicts WHERE global_id = ?)")
            args.append(global_id)
        elif model_id is not None:
            where.append("i.sha256 IN (SELECT sha256 FROM image_depicts WHERE model_id = ?)")
            args.append(model_id)
        if time_from_epoch is not None:
            where.append("i.captured_epoch >= ?")
            args.append(time_from_epoch)
        if time_to_epoch is not None:
            where.append("i.captured_epoch <= ?")
            args.append(time_to_epoch)
        if bbox is not None:
            min_lon, min_lat, max_lon, max_lat = bbox
            where.append("i.lat BETWEEN ? AND ?")
            args += [min_lat, max_lat]
            if min_lon <= max_lon:
                where.append("i.lon BETWEEN ? AND ?")
                args += [min_lon, max_lon]
            else:  # across the antimeridian
                where.append("(i.lon >= ? OR i.lon <= ?)")
                args += [min_lon, max_lon]
        if status is not None:
            where.append("i.status = ?")
            args.append(status)
        clause = (" WHERE " + " AND ".join(where)) if where else ""
        direction = "ASC" if oldest_first else "DESC"
        db = self.index.read()
        total = db.execute(f"SELECT COUNT(*) FROM images i{clause}", args).fetchone()[0]
        rows = db.execute(
            f"SELECT {', '.join('i.' + c.strip() for c in _COLUMNS.split(','))} FROM images i{clause}"
            f" ORDER BY i.captured_epoch IS NULL, i.captured_epoch {direction}, i.uploaded_at {direction},"
            " i.sha256 LIMIT ? OFFSET ?",
            [*args, limit, offset],
        ).fetchall()
        links = self.depicts_of([r["sha256"] for r in rows])
        return [_record(r, links.get(r["sha256"], []), placement=placement) for r in rows], total

    def depicts_of(self, hashes: list[str]) -> dict[str, list[Depicted]]:
        """The element links of many photos in one query per 500 (SQLite's variable limit), each
        list best first."""
        out: dict[str, list[Depicted]] = {}
        cursor = self.index.read().cursor()
        cursor.row_factory = None  # plain tuples: a scene's page holds hundreds of links
        for i in range(0, len(hashes), 500):
            chunk = hashes[i:i + 500]
            rows = cursor.execute(
                "SELECT sha256, model_id, global_id, ifc_class, name, score, coverage, visibility, distance_m"
                f" FROM image_depicts WHERE sha256 IN ({','.join('?' * len(chunk))})"
                " ORDER BY sha256, score DESC, distance_m", chunk,
            ).fetchall()
            for sha, *link in rows:
                out.setdefault(sha, []).append(Depicted(*link))
        return out

    def scene_photo_stats(self, scene_id: str | None = None) -> dict[str, PhotoStats]:
        """Per scene with photos (every scene, or the one given): how many, how many registered, the
        earliest and latest capture times (one grouped query, for the scenes list)."""
        where, args = ("scene_id = ?", [scene_id]) if scene_id is not None else ("scene_id IS NOT NULL", [])
        rows = self.index.read().execute(
            "SELECT scene_id, COUNT(*), SUM(status = 'registered'), MIN(captured_epoch), MAX(captured_epoch)"
            f" FROM images WHERE {where} GROUP BY scene_id", args,
        ).fetchall()
        return {r[0]: PhotoStats(r[1], r[2] or 0, r[3], r[4]) for r in rows}

    def known_hashes(self) -> set[str]:
        return {r[0] for r in self.index.read().execute("SELECT sha256 FROM images")}

    # ---- claims: the ingests' intents -----------------------------------------------------------
    @contextmanager
    def claim(
        self, sha256: str, graph: str, *, recover: Callable[[IngestIntent], None] | None = None,
        wait_s: float = 60.0, poll_s: float = 0.02,
    ) -> Iterator[bool]:
        """Exclusive right to ingest ``sha256`` into the named graph ``graph``, recorded as this
        process's :class:`IngestIntent` before the caller's first store write. Yields False when
        the image got stored meanwhile (by the claim's previous holder): the caller then returns the
        existing record. The claim of a dead process is taken over at once: ``recover`` is first
        called with its intent to undo what it wrote (when ``recover`` raises, the intent is left
        for the next recovery and the error goes up). Released on exit unless :meth:`insert`
        consumed it."""
        me = owner_token()
        deadline = time.monotonic() + wait_s
        while True:
            inherited = None
            with self.index.write() as db:
                if db.execute("SELECT 1 FROM images WHERE sha256 = ?", (sha256,)).fetchone():
                    got, stored = False, True
                else:
                    stored = False
                    row = db.execute("SELECT claimed_at, owner, graph FROM image_claims WHERE sha256 = ?",
                                     (sha256,)).fetchone()
                    now = time.time()
                    got = row is None or _abandoned(row[1], row[0], now)
                    if row is None:
                        db.execute("INSERT INTO image_claims VALUES (?, ?, ?, ?)", (sha256, now, me, graph))
                    elif got:  # taken over, still naming the graph the dead one wrote to
                        inherited = IngestIntent(sha256, row[1], row[2], row[0])
                        db.execute("UPDATE image_claims SET claimed_at = ?, owner = ? WHERE sha256 = ?",
                                   (now, me, sha256))
            if stored:
                yield False
                return
            if got:
                break
            if time.monotonic() > deadline:
                raise ClaimTimeoutError(f"another upload of image {sha256[:12]} is still in progress")
            time.sleep(poll_s)
        if inherited is not None:
            try:
                if recover is not None:
                    recover(inherited)
            except BaseException:
                self.abandon(sha256)
                raise
            with self.index.write() as db:
                db.execute("UPDATE image_claims SET graph = ? WHERE sha256 = ?", (graph, sha256))
        try:
            yield True
        finally:
            self.release(sha256, me)

    def release(self, sha256: str, owner: str | None = None) -> None:
        """Drop a claim (only ``owner``'s, when given): nothing of its ingest is left in any store."""
        with self.index.write() as db:
            if owner is None:
                db.execute("DELETE FROM image_claims WHERE sha256 = ?", (sha256,))
            else:
                db.execute("DELETE FROM image_claims WHERE sha256 = ? AND owner = ?", (sha256, owner))

    def abandon(self, sha256: str) -> None:
        """Leave a claim whose undoing failed to the next recovery (its owner cleared: dead)."""
        with self.index.write() as db:
            db.execute("UPDATE image_claims SET owner = NULL WHERE sha256 = ?", (sha256,))

    def take_over(self, intent: IngestIntent) -> bool:
        """Make a dead process's intent this process's (for recovery), unless someone did first."""
        with self.index.write() as db:
            return db.execute(
                "UPDATE image_claims SET owner = ?, claimed_at = ? WHERE sha256 = ? AND owner IS ?"
                " AND claimed_at = ?", (owner_token(), time.time(), intent.sha256, intent.owner, intent.claimed_at),
            ).rowcount == 1

    def intents(self) -> list[IngestIntent]:
        """Every open ingest intent (live and dead owners)."""
        return [IngestIntent(*tuple(r)) for r in self.index.read().execute(
            "SELECT sha256, owner, graph, claimed_at FROM image_claims ORDER BY claimed_at")]

    def abandoned_intents(self) -> list[IngestIntent]:
        """The open intents whose process is gone (the half-written photos to roll back)."""
        now = time.time()
        return [i for i in self.intents() if _abandoned(i.owner, i.claimed_at, now)]

    def claimed(self, sha256: str) -> bool:
        """Whether a live ingest holds ``sha256`` right now."""
        row = self.index.read().execute("SELECT claimed_at, owner FROM image_claims WHERE sha256 = ?",
                                        (sha256,)).fetchone()
        return row is not None and not _abandoned(row[1], row[0], time.time())

    # ---- orphans ---------------------------------------------------------------------------------
    def note_orphans(self, sha256: str, keys: list[str]) -> None:
        with self.index.write() as db:
            db.executemany(
                "INSERT OR REPLACE INTO image_orphans VALUES (?, ?, ?)", [(k, sha256, time.time()) for k in keys]
            )

    def orphans(self, limit: int = 50) -> list[tuple[str, str]]:
        return [tuple(r) for r in self.index.read().execute(
            "SELECT key, sha256 FROM image_orphans ORDER BY noted_at LIMIT ?", (limit,)
        )]

    def forget_orphan(self, key: str) -> None:
        with self.index.write() as db:
            db.execute("DELETE FROM image_orphans WHERE key = ?", (key,))
