"""``campata backup DIR`` / ``campata restore DIR``: the index, every named graph and every lake
object together, taken while the platform serves, for either kind of store.

Layout of DIR::

    index.sqlite         SQLite's online backup of the index (catalogue, photos, jobs, users)
    graphs/NNNNN.nt      each named graph as N-Triples
    lake/<key>           each lake object's bytes
    manifest.json        what is where, with counts and SHA-256 hashes; written last, so a backup
                         without it is incomplete

Consistency while uploads go on: the three parts are taken in the order opposite to an ingest's
writes (an ingest writes lake, then graph, then index; the backup copies index, then graph, then
lake), so every photo and model the index snapshot holds is in the graph dump, and every one of
those in the lake copy. What the later parts hold beyond the index snapshot (ingests in flight)
is settled at restore by the same recovery and repairs as after a crash (:mod:`.image_recovery`,
:mod:`.fsck`). The snapshot's in-flight ingests and running jobs belong to no process of the
restored platform: their owners are cleared (rolled back, queued again at restore).

A restore goes into empty stores only; it loads the three parts, checks each against the
manifest (counts and hashes), then recovers and repairs.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import sqlite3
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from campata.index import utc_now
from campata.services.errors import PlatformError
from campata.stores.graph.base import RdfFormat

if TYPE_CHECKING:
    from campata.platform import Platform

MANIFEST = "manifest.json"
FORMAT_VERSION = 1
CHUNK_BYTES = 1 << 20


class BackupError(PlatformError):
    """A backup or restore that cannot go ahead (a non-empty target, a damaged backup)."""


def graph_digest(path: Path) -> tuple[int, str]:
    """(triples, SHA-256 of the sorted N-Triples lines) of a dump: the same for the same graph
    whatever order or store wrote it."""
    lines = sorted(line for line in path.read_bytes().splitlines() if line.strip())
    h = hashlib.sha256()
    for line in lines:
        h.update(line.rstrip() + b"\n")
    return len(lines), h.hexdigest()


def _file_sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while chunk := f.read(CHUNK_BYTES):
            h.update(chunk)
    return h.hexdigest()


def _fsync(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


@dataclass
class Manifest:
    created_at: str
    stores: dict[str, str]
    index: dict
    graphs: list[dict] = field(default_factory=list)
    objects: list[dict] = field(default_factory=list)

    def summary(self) -> str:
        return (f"{self.index['photos']} photos, {self.index['models']} models, {self.index['scenes']} scenes; "
                f"{len(self.graphs)} graphs ({sum(g['triples'] for g in self.graphs)} triples); "
                f"{len(self.objects)} lake objects ({sum(o['size'] for o in self.objects)} bytes)")


def _index_counts(db: sqlite3.Connection) -> dict[str, int]:
    def count(table: str) -> int:
        try:
            return db.execute(f"SELECT COUNT(*) FROM {table}").fetchone()[0]
        except sqlite3.OperationalError:  # a table no part has created yet
            return 0

    return {"photos": count("images"), "models": count("models"), "scenes": count("scenes")}


def backup(platform: Platform, directory: Path) -> Manifest:
    """Copy index, graphs and lake into ``directory`` (new or empty) while the platform serves."""
    directory = Path(directory)
    if directory.exists() and any(directory.iterdir()):
        raise BackupError(f"{directory} is not empty: a backup goes into a new or empty folder")
    (directory / "graphs").mkdir(parents=True, exist_ok=True)
    (directory / "lake").mkdir(exist_ok=True)

    # 1. the index, as one consistent snapshot (SQLite's online backup), with the owners of its
    #    in-flight ingests and running jobs cleared: none of them is a process of the restored platform
    index_file = directory / "index.sqlite"
    source = sqlite3.connect(platform.settings.index_path)
    target = sqlite3.connect(index_file)
    try:
        source.backup(target)
        with target:
            target.execute("UPDATE image_claims SET owner = NULL")
            target.execute("UPDATE jobs SET status = 'queued', worker = NULL, stage = 'queued', percent = 0,"
                           " message = 'queued again: the backup was taken while it ran' WHERE status = 'running'")
        counts = _index_counts(target)
    finally:
        target.close()
        source.close()
    _fsync(index_file)

    # 2. every named graph
    graphs = []
    for n, iri in enumerate(platform.graph.named_graphs()):
        path = directory / "graphs" / f"{n:05d}.nt"
        platform.graph.dump_graph(iri, path)
        triples, digest = graph_digest(path)
        _fsync(path)
        graphs.append({"iri": iri, "file": f"graphs/{path.name}", "triples": triples, "sha256": digest})

    # 3. every lake object
    objects = []
    for info in platform.lake.list(""):
        path = directory / "lake" / info.key
        path.parent.mkdir(parents=True, exist_ok=True)
        h, size = hashlib.sha256(), 0
        with platform.lake.open(info.key) as src, open(path, "wb") as out:
            while chunk := src.read(CHUNK_BYTES):
                h.update(chunk)
                size += len(chunk)
                out.write(chunk)
            out.flush()
            os.fsync(out.fileno())
        objects.append({"key": info.key, "size": size, "sha256": h.hexdigest(), "content_type": info.content_type})

    manifest = Manifest(
        created_at=utc_now(), stores={"graph": platform.settings.graph, "lake": platform.settings.lake},
        index={"file": "index.sqlite", "sha256": _file_sha256(index_file), **counts}, graphs=graphs, objects=objects)
    partial = directory / (MANIFEST + ".partial")
    partial.write_text(json.dumps({"format": FORMAT_VERSION, **manifest.__dict__}, indent=1))
    _fsync(partial)
    os.replace(partial, directory / MANIFEST)
    return manifest


def read_manifest(directory: Path) -> Manifest:
    path = Path(directory) / MANIFEST
    try:
        record = json.loads(path.read_text())
    except FileNotFoundError:
        raise BackupError(f"{directory} holds no complete backup (no {MANIFEST})") from None
    except ValueError as e:
        raise BackupError(f"{path} is damaged: {e}") from None
    if record.pop("format", None) != FORMAT_VERSION:
        raise BackupError(f"{path} is of another backup format")
    return Manifest(**record)


@dataclass
class RestoreReport:
    manifest: Manifest
    settled: list[str]
    """What recovery and repairs did with the ingests in flight at backup time."""


def _check_empty(platform: Platform) -> None:
    db = platform.index.read()
    held = {k: v for k, v in _index_counts(db).items() if v}
    if held or platform.graph.named_graphs() or next(iter(platform.lake.list("")), None) is not None:
        raise BackupError("the platform to restore into is not empty: restore into a new data directory "
                          "(and new, empty graph store and lake)")


def verify(directory: Path, manifest: Manifest) -> None:
    """Every file of the backup against the manifest's hashes (a damaged backup is refused)."""
    directory = Path(directory)
    if _file_sha256(directory / manifest.index["file"]) != manifest.index["sha256"]:
        raise BackupError("the backup's index does not match its manifest")
    for g in manifest.graphs:
        if graph_digest(directory / g["file"]) != (g["triples"], g["sha256"]):
            raise BackupError(f"the backup of graph <{g['iri']}> does not match its manifest")
    for o in manifest.objects:
        path = directory / "lake" / o["key"]
        if not path.is_file() or _file_sha256(path) != o["sha256"]:
            raise BackupError(f"the backup of lake object {o['key']} does not match its manifest")


def restore(platform: Platform, directory: Path) -> RestoreReport:
    """Load a backup into the empty stores of ``platform`` (opened with ``recover=False`` and no
    job workers), then settle what was in flight at backup time. Refuses a damaged backup."""
    from campata.services import fsck
    from campata.services.image_recovery import recover_ingests

    directory = Path(directory)
    manifest = read_manifest(directory)
    verify(directory, manifest)
    _check_empty(platform)
    source = sqlite3.connect(directory / manifest.index["file"])
    target = sqlite3.connect(platform.settings.index_path)
    try:
        source.backup(target)
    finally:
        target.close()
        source.close()
    for g in manifest.graphs:
        _load_graph(platform, g["iri"], directory / g["file"])
    for o in manifest.objects:
        platform.lake.put_file(o["key"], directory / "lake" / o["key"], o["content_type"])
    settled = []
    if rolled := recover_ingests(platform):
        settled.append(f"rolled back {rolled} photo ingests that were in flight")
    report = fsck.check(platform)
    if not report.clean:
        settled += fsck.repair(platform, report)
    return RestoreReport(manifest, settled)


def _load_graph(platform: Platform, graph_iri: str, dump: Path) -> None:
    """Load a graph's dump into the empty graph ``graph_iri``. Statements longer than the stores'
    N-Triples loader reads (:data:`~campata.ifc2rdf.ntriples.MAX_STATEMENT_BYTES`; a value stored
    through SPARQL Update, whose parser has no such bound, can be) go in by SPARQL Update, the rest
    by the loader. A graph with blank nodes in such a statement is not expected: the platform
    writes none into its graphs."""
    from campata.ifc2rdf.ntriples import MAX_STATEMENT_BYTES
    from campata.terms import iri

    with open(dump, "rb") as f:
        long_lines = [line for line in f if len(line) > MAX_STATEMENT_BYTES]
    if not long_lines:
        platform.graph.replace_graph(graph_iri, dump, RdfFormat.NTRIPLES)
        return
    short = platform.tmp_dir / f"{dump.name}.short.nt"
    try:
        with open(dump, "rb") as src, open(short, "wb") as dst:
            for line in src:
                if len(line) <= MAX_STATEMENT_BYTES:
                    dst.write(line)
        platform.graph.replace_graph(graph_iri, short, RdfFormat.NTRIPLES)
    finally:
        short.unlink(missing_ok=True)
    for line in long_lines:
        platform.graph.update(f"INSERT DATA {{ GRAPH {iri(graph_iri)} {{ {line.decode('utf-8')} }} }}")


def remove_incomplete(directory: Path) -> None:
    """Remove what a failed backup wrote into ``directory``."""
    shutil.rmtree(directory, ignore_errors=True)
