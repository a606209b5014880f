"""``campata import-images DIR [--scene NAME]``: bulk import of photos into a scene.

Every JPEG under DIR (recursively; .jpg .jpeg .jpe .jfif, any case; hidden files and folders
*inside* DIR are left out, whatever folders DIR itself lies in) goes through the same ingest as
``POST /api/images``. Resumable: files whose SHA-256 is already stored are skipped without being
read twice, so an interrupted import is finished by running the same command again. Prints a
progress bar, then the registered, unregistered and rejected files with their reasons. Without
``--scene`` each photo goes, as through the API without ``scene_id``, to the scene of the nearest
model within 200 m of its position, else to the platform-wide inbox (counted as unregistered).

With ``--scene``, a photo farther than ``--max-distance-m`` (default 2 km) from every model of the
scene goes to the inbox with a warning (``--far inbox``, the default) or is refused
(``--far refuse``); a scene without a placed model yet takes every photo. A photo already stored in
the inbox is moved into the scene (within the same distance). A store that fails stops the import
with exit code 1 (what was imported stays imported).
"""

from __future__ import annotations

import getpass
import hashlib
from collections import Counter
from pathlib import Path
from typing import Annotated

import typer

from campata.auth.schema import DEFAULT_ORGANISATION

JPEG_SUFFIXES = {".jpg", ".jpeg", ".jpe", ".jfif"}


def find_photos(directory: Path) -> list[Path]:
    """The JPEGs under ``directory``, leaving out hidden names below it (only the part of the path
    inside ``directory`` counts: a checkout under ``~/.local`` still finds its photos)."""
    return sorted(
        p for p in directory.rglob("*")
        if p.is_file() and p.suffix.lower() in JPEG_SUFFIXES
        and not any(part.startswith(".") for part in p.relative_to(directory).parts)
    )


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while chunk := f.read(1024 * 1024):
            h.update(chunk)
    return h.hexdigest()


def register(app: typer.Typer) -> None:
    @app.command("import-images")
    def import_images(
        directory: Annotated[Path, typer.Argument(exists=True, file_okay=False, dir_okay=True, readable=True,
                                                  help="Folder of photos (searched recursively).")],
        scene: Annotated[str | None, typer.Option(
            "--scene", help="Scene name (created when missing). Default: chosen per photo by proximity, "
                            "else the inbox.")] = None,
        organisation: Annotated[str, typer.Option(
            "--organisation", "-o", help="With --scene: the organisation of the scene.")] = DEFAULT_ORGANISATION,
        author: Annotated[str | None, typer.Option(help="Author recorded for the photos (default: your login).")] = None,
        max_distance_m: Annotated[float, typer.Option(
            "--max-distance-m", min=0.0,
            help="With --scene: how far a photo may lie from every model of the scene.")] = 2000.0,
        far: Annotated[str, typer.Option(
            "--far", help="With --scene, a photo farther than --max-distance-m: 'inbox' (kept there, with a "
                          "warning) or 'refuse' (not imported).")] = "inbox",
    ) -> None:
        """Import every JPEG under DIRECTORY into a scene, with its pose, placement and element links."""
        from rich.console import Console
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

        from campata.commands.platform import _platform
        from campata.config import Settings
        from campata.services import images as image_service
        from campata.images.validate import ImageRejectedError
        from campata.services import scenes as scene_service
        from campata.stores.graph.base import GraphStoreError
        from campata.stores.lake.base import LakeError

        if far not in ("inbox", "refuse"):
            raise typer.BadParameter("--far must be 'inbox' or 'refuse'")
        console = Console()
        err = Console(stderr=True)
        photos = find_photos(directory)
        who = author or getpass.getuser()
        with _platform(Settings()) as platform:
            if scene is not None:
                from campata.commands.platform import _check_organisation

                _check_organisation(organisation)
                target, created = scene_service.ensure_scene(platform, scene, organisation)
                target_id: str | None = target.id
                typer.echo(f"{'created' if created else 'using'} scene '{target.name}' ({target.id}); "
                           f"{len(photos)} photo(s) under {directory}")
            else:
                target_id = None
                typer.echo(f"scene chosen per photo by proximity (else the inbox); {len(photos)} photo(s) "
                           f"under {directory}")
            store = image_service.image_store(platform)
            known = store.known_hashes()
            counts: Counter[str] = Counter()
            rows: list[tuple[str, str, str]] = []
            failure: str | None = None
            with Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                          TimeRemainingColumn(), console=console, transient=True) as progress:
                task = progress.add_task("importing", total=len(photos))
                for path in photos:
                    rel = str(path.relative_to(directory))
                    progress.update(task, description=rel[-40:])
                    try:
                        sha = _sha256(path)
                        if sha in known:
                            moved = _into_scene(platform, sha, target_id, max_distance_m) if target_id else None
                            if moved is None:
                                counts["skipped"] += 1
                            elif moved.scene_id is None:
                                counts["skipped"] += 1
                                rows.append(("unregistered", rel, f"{moved.problem} (inbox)"))
                            else:
                                counts["moved"] += 1
                                rows.append(("moved", rel, "from the inbox into the scene"))
                            progress.advance(task)
                            continue
                        data = path.read_bytes()
                        outcome = image_service.ingest_image(
                            platform, data, filename=path.name, scene_id=target_id, author=who, sha256=sha,
                            scene_radius_m=max_distance_m if target_id else None, far_photos=far)
                        rec = outcome.record
                        known.add(rec.sha256)
                        if not outcome.created:
                            counts["skipped"] += 1
                        elif rec.status == "registered":
                            counts["registered"] += 1
                            notes = "".join(f"; {n}" for n in rec.pose.get("notes") or ())
                            rows.append(("registered", rel, f"{rec.pose['source']}, {len(rec.depicts)} element(s){notes}"))
                        else:
                            counts["unregistered"] += 1
                            where = " (inbox)" if rec.scene_id is None else ""
                            rows.append(("unregistered", rel, f"{rec.problem or ''}{where}"))
                    except ImageRejectedError as exc:
                        counts["rejected"] += 1
                        rows.append(("rejected", rel, f"{exc.reason}: {exc}"))
                    except image_service.FarFromSceneError as exc:
                        counts["refused"] += 1
                        rows.append(("refused", rel, str(exc)))
                    except OSError as exc:
                        counts["rejected"] += 1
                        rows.append(("rejected", rel, f"unreadable: {exc.strerror or exc}"))
                    except (GraphStoreError, LakeError) as exc:
                        failure = f"a store failed at {rel}: {exc}"
                        break
                    progress.advance(task)
            for status, rel, why in rows:
                typer.echo(f"  {status:<12} {rel}: {why}")
            summary = (f"registered {counts['registered']}, unregistered {counts['unregistered']}, "
                       f"rejected {counts['rejected']}, already imported {counts['skipped']}")
            if counts["moved"]:
                summary += f", moved from the inbox {counts['moved']}"
            if counts["refused"]:
                summary += f", refused as too far from the scene {counts['refused']}"
            typer.echo(summary)
            if failure:
                err.print(f"{failure}; run the same command again to resume")
                raise typer.Exit(1)


def _into_scene(platform, sha256: str, scene_id: str, max_distance_m: float):
    """A stored photo that waits in the inbox, moved into ``scene_id`` unless it lies farther than
    ``max_distance_m`` from every model of it (then returned as it is, with the reason). None for a
    photo that is in a scene already (left where it is)."""
    from dataclasses import replace

    from campata.services import images as image_service

    rec = image_service.get_image(platform, sha256)
    if rec.scene_id is not None:
        return None
    pose = image_service.pose_from_json(rec.pose) if rec.pose is not None else None
    far = image_service.far_from_scene(platform, pose, scene_id, max_distance_m)
    if far is not None:
        return replace(rec, problem=f"{far}: kept in the inbox")
    return image_service.move_image(platform, sha256, scene_id)

