"""``campata serve``, ``campata demo``, ``campata import-ifc`` and ``campata rebuild-index``.

Each prints what it did on stdout; errors go to stderr with exit code 1. They open the stores named
by the ``CAMPATA_*`` settings; with the embedded store, only one process may hold it, so ``demo``
and ``import-ifc`` run while ``serve`` is stopped (``make run`` runs ``demo --if-empty`` first).
"""

from __future__ import annotations

import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated

import typer

from campata.config import InsecureSettingsError, Settings, check_secrets
from campata.auth.schema import DEFAULT_ORGANISATION


def _fail(message: str) -> typer.Exit:
    typer.echo(f"error: {message}", err=True)
    return typer.Exit(1)


@contextmanager
def _platform(settings: Settings) -> Iterator:
    """Open the platform (job workers in this process, the converter in a child process, so a file
    that crashes it fails its job with a message instead of this command); any platform error
    ends the command with exit 1 and a message."""
    from campata.ifc.errors import IfcError
    from campata.platform import open_platform
    from campata.services.errors import PlatformError
    from campata.stores.graph.base import GraphStoreError
    from campata.stores.lake.base import LakeError

    try:
        check_secrets(settings)
        platform = open_platform(settings, start_jobs=True, isolate_jobs=True, upgrade_graphs=False)
    except InsecureSettingsError as e:
        raise _fail(str(e)) from None
    except (GraphStoreError, LakeError, OSError) as e:
        hint = " (is 'campata serve' running on the same data directory?)" if "lock" in str(e).lower() else ""
        raise _fail(f"could not open the stores: {e}{hint}") from None
    try:
        yield platform
    except (PlatformError, IfcError) as e:
        raise _fail(str(e)) from None
    except (GraphStoreError, LakeError) as e:
        raise _fail(f"a store failed: {e}") from None
    finally:
        platform.close()


def _wait_for_job(platform, job_id: str) -> object:
    """Print the job's stages as it runs; return it when finished."""
    last = None
    while True:
        job = platform.index.get_job(job_id)
        if job.finished:
            return job
        if job.stage != last:
            typer.echo(f"  {job.stage} ({job.percent:.0f} %)")
            last = job.stage
        time.sleep(0.2)


def _describe(model) -> str:
    parts = [f"model {model.id} '{model.name}': {model.status}"]
    if model.ifc_schema:
        parts.append(f"{model.ifc_schema}, {model.element_count} elements, {model.triple_count} triples")
    if model.georeference:
        g = model.georeference
        parts.append(f"origin {g['latitude_deg']:.6f}, {g['longitude_deg']:.6f} ({g['source']})")
    if model.message:
        parts.append(model.message)
    return "; ".join(parts)


def import_path(platform, path: Path, scene_name: str, *, name: str | None = None,
                georeference: dict | None = None, organisation: str = DEFAULT_ORGANISATION) -> object:
    """Import a local IFC file into the named scene of ``organisation`` (created when missing) and
    parse it now."""
    from campata.services import models as model_service
    from campata.services import scenes as scene_service
    from campata.services.uploads import spool_file

    with open(path, "rb") as f:
        received = spool_file(f, platform.tmp_dir, platform.settings.max_ifc_upload_bytes, path.name)
    try:
        scene, created = scene_service.ensure_scene(platform, scene_name, organisation)
    except BaseException:
        received.discard()
        raise
    before = next((m for m in platform.index.list_models(scene.id, include_hidden=True)
                   if m.sha256 == received.sha256), None)
    try:
        model, new = model_service.import_file(platform, scene.id, received, name=name, georeference=georeference)
    except BaseException:
        # A refused file leaves no empty scene behind: the scene made for it goes again.
        if created and not scene_service.scene_summaries(platform, scene.id):  # no model, no photo
            scene_service.delete_scene(platform, scene.id)
        raise
    typer.echo(f"{'created' if created else 'using'} scene '{scene.name}' ({scene.id})")
    if new:
        typer.echo(f"stored {path.name} ({model.size_bytes} bytes, sha256 {model.sha256[:12]}...); parsing")
    elif before is not None and model.job_id != before.job_id:
        what = "applying the georeference given" if georeference is not None else "parsing it again"
        typer.echo(f"the scene already holds this file (model {model.id}): {what}")
    elif model.status in ("queued", "parsing"):
        typer.echo(f"the scene already holds this file (model {model.id}), being parsed; waiting")
    else:
        hint = "" if georeference is not None else (
            "; to give it a georeference, run again with --lat/--lon (and --alt, --azimuth)"
            if model.status == "not_georeferenced" else "")
        typer.echo(f"the scene already holds this file (sha256 {model.sha256[:12]}...): {_describe(model)}{hint}")
        return model
    job = _wait_for_job(platform, model.job_id)
    model = platform.index.get_model(model.id, include_hidden=True)
    if job.status == "failed":
        raise _fail(f"parsing {path.name} failed: {job.message}")
    typer.echo(_describe(model))
    return model


def _url_host(host: str) -> str:
    """
    >>> _url_host("0.0.0.0"), _url_host("::1"), _url_host("192.168.1.20")
    ('127.0.0.1', '[::1]', '192.168.1.20')
    """
    if host in ("0.0.0.0", ""):
        return "127.0.0.1"
    return f"[{host}]" if ":" in host else host


def _prepare_https(settings: Settings, host: str, port: int, extra_names: list[str]) -> dict:
    """Make or renew the local CA and the server certificate, print where the phone goes and how
    it trusts the CA; returns uvicorn's TLS options."""
    import segno

    from campata.tls import CA_DOWNLOAD_NAME, TlsSetupError, certificate_names, ensure_server_certificate, lan_addresses

    try:
        bound = [] if host in ("0.0.0.0", "::", "") else [host]
        cert = ensure_server_certificate(settings.tls_dir, certificate_names([*bound, *extra_names]))
    except TlsSetupError as e:
        raise _fail(str(e)) from None
    if cert.ca_created:
        typer.echo(f"created a local certificate authority: {cert.ca_cert} (its key stays beside it, mode 0600)")
    if cert.issued:
        typer.echo(f"issued the server certificate for {', '.join(cert.names)} "
                   f"(valid until {cert.not_after:%Y-%m-%d})")
    if host in ("0.0.0.0", "::", ""):
        lan = [str(a) for a in lan_addresses()]
        addresses = lan or ["localhost"]
        if not lan:
            typer.echo("warning: no LAN address found: is this computer on the phone's network?")
    else:
        addresses = [host]
    base = [f"https://{_url_host(a)}:{port}" for a in addresses]
    typer.echo(f"serving Campata over HTTPS at {base[0]} (graph: {settings.graph}, lake: {settings.lake}, "
               f"data: {settings.data_dir})")
    for other in base[1:]:
        typer.echo(f"  also at {other}")
    ar = f"{base[0]}/ar"
    typer.echo(f"\ninspector's AR page: {ar}\n")
    qr = segno.make(ar, error="m")
    try:
        qr.terminal(out=sys.stdout, compact=True, border=2)  # half blocks: two modules per character
    except UnicodeEncodeError:  # a terminal without Unicode: ANSI colours instead
        qr.terminal(out=sys.stdout, border=2)
    typer.echo(
        "\nThe phone trusts this server once it trusts the platform's local CA (once per phone):\n"
        f"  1. on the phone open {base[0]}/ca.crt (accept the browser's warning this one time) and save\n"
        f"     {CA_DOWNLOAD_NAME};\n"
        "  2. Android: Settings > Security > Encryption & credentials > Install a certificate >\n"
        "     CA certificate, and choose that file (on some phones under Security & privacy >\n"
        "     More security settings);\n"
        f"  3. open {ar} again: the address bar shows a padlock, and Start AR and Connect RTK work.\n"
        f"The CA certificate is also at {cert.ca_cert}; its private key never leaves this computer.\n"
    )
    return {"ssl_certfile": str(cert.cert), "ssl_keyfile": str(cert.key)}


def _ingest_demo_photos(platform, scene_id: str, spans: int) -> None:
    """The demo inspection's photos into the demo scene (those already stored are left as they are)."""
    from campata.demo import inspection

    if spans != inspection.SPANS:
        typer.echo(f"the demo photos were taken of the {inspection.SPANS}-span viaduct: not ingested for {spans} spans")
        return
    started = time.monotonic()
    created, existing = inspection.ingest_demo_photos(platform, scene_id)
    if created:
        typer.echo(f"ingested {created} photos of the demo inspections in {time.monotonic() - started:.1f} s"
                   + (f" ({existing} stored before)" if existing else ""))
    elif existing:
        typer.echo(f"the {existing} photos of the demo inspections are stored already: nothing to do")


def _admin_token_hint(settings: Settings) -> str | None:
    """How to get an admin token when ``serve`` printed none (users existed before its first
    start), or None when an admin holds an active token already."""
    from datetime import UTC, datetime

    from campata.auth import AuthStore, Role

    store = AuthStore.open(settings)
    try:
        admins = [u.name for u in store.list_users() if u.role is Role.ADMIN]
        now = datetime.now(UTC)
        if any(t.active(now) for name in admins for t in store.list_tokens(name)):
            return None
    finally:
        store.close()
    if not admins:
        return ("note: no user has the admin role, so no admin token was shown; make one with\n"
                "  campata users add admin --role admin && campata tokens create admin")
    return (f"note: no admin has an active API token; issue one with\n  campata tokens create {admins[0]}")


def _check_organisation(organisation: str) -> None:
    """Exit with a message unless ``organisation`` exists (``campata orgs list``)."""
    from campata.auth import AuthStore, OrganisationNotFoundError

    store = AuthStore.open(Settings())
    try:
        store.get_organisation(organisation)
    except OrganisationNotFoundError as e:
        raise _fail(f"{e}: create it with 'campata orgs add'") from None
    finally:
        store.close()


def register(app: typer.Typer) -> None:
    @app.command()
    def serve(
        host: Annotated[str | None, typer.Option(
            help="Address to bind (default: CAMPATA_HOST; with --https all interfaces, 0.0.0.0).")] = None,
        port: Annotated[int | None, typer.Option(
            min=1, max=65535, help="Port (default: CAMPATA_PORT; with --https CAMPATA_HTTPS_PORT, 8443).")] = None,
        https: Annotated[bool, typer.Option(
            "--https", help="Serve HTTPS for phones on the LAN, with a certificate from a local CA made once "
                            "under the data directory.")] = False,
        names: Annotated[list[str] | None, typer.Option(
            "--name", help="With --https: another host name or address the certificate must cover (repeatable).")] = None,
    ) -> None:
        """Run the platform (API, browser client and job workers) with uvicorn."""
        import uvicorn

        from campata.auth.dependencies import ensure_first_admin
        from campata.main import create_app

        settings = Settings()
        https = https or settings.https
        try:
            check_secrets(settings)
        except InsecureSettingsError as e:
            raise _fail(str(e)) from None
        if settings.mode == "local":
            token = ensure_first_admin(settings)
            if token is not None:
                typer.echo("first start: created user 'admin'. Its API token, shown only this once:")
                typer.echo(f"  {token}")
                typer.echo("  to sign in on the pages, give it a password: campata users passwd admin")
            else:
                hint = _admin_token_hint(settings)
                if hint:
                    typer.echo(hint)
        tls = {}
        if https:
            host = host or "0.0.0.0"
            port = port or settings.https_port
            settings = settings.model_copy(update={"https": True})
            tls = _prepare_https(settings, host, port, names or [])
        else:
            host = host or settings.host
            port = port or settings.port
            typer.echo(f"serving Campata at http://{_url_host(host)}:{port} (graph: {settings.graph}, "
                       f"lake: {settings.lake}, data: {settings.data_dir})")
            typer.echo(f"  inspector's AR page: http://{_url_host(host)}:{port}/ar  (start page /, API /api/docs)")
        if not (settings.client_root / "index.html").is_file():
            typer.echo(f"note: the client is not built ({settings.client_root}): run `make run` to build and serve it")
        from campata.commands.running import loopback_url, recorded
        from campata.tls import CA_CERT_FILE

        ca_cert = str(settings.tls_dir / CA_CERT_FILE) if https else None
        # Other commands (campata sparql) reach this server while it holds the embedded store.
        with recorded(settings.data_dir, loopback_url(host, port, https), ca_cert):
            uvicorn.run(create_app(settings), host=host, port=port, log_level="info", **tls)

    @app.command()
    def demo(
        if_empty: Annotated[bool, typer.Option("--if-empty", help="Do nothing when the store holds any scene.")] = False,
        spans: Annotated[int, typer.Option(min=1, max=2000, help="Spans of the generated viaduct.")] = 9,
    ) -> None:
        """Load the demo viaduct into the 'Volto Santo' scene with two inspections' photos of it (once;
        again changes nothing).

        The viaduct is generated as IFC4X3_ADD2, georeferenced near the Volto Santo viaduct in Naples;
        the photos were rendered from it along simulated walks (campata.demo.inspection) and are
        ingested like any upload: placed and linked to the elements they show.
        """
        from campata.demo.viaduct import DEMO_SCENE_NAME, write_viaduct
        from campata.services import scenes as scene_service

        settings = Settings()
        with _platform(settings) as platform:
            count = platform.index.scene_count()
            if if_empty and count:
                typer.echo(f"the store holds {count} scene(s): demo not loaded")
                return
            scene = scene_service.find_scene(platform, DEMO_SCENE_NAME)
            loaded = [m for m in platform.index.list_models(scene.id) if m.status != "failed"] if scene else []
            if loaded:
                typer.echo(f"scene '{DEMO_SCENE_NAME}' already holds {len(loaded)} model(s)")
            else:
                with tempfile.TemporaryDirectory(dir=platform.tmp_dir) as tmp:
                    path = write_viaduct(Path(tmp) / "volto-santo-viaduct.ifc", spans=spans)
                    typer.echo(f"generated {path.name} ({path.stat().st_size} bytes, {spans} spans)")
                    import_path(platform, path, DEMO_SCENE_NAME, name="Volto Santo viaduct")
                scene = scene_service.find_scene(platform, DEMO_SCENE_NAME)
            _ingest_demo_photos(platform, scene.id, spans)

    @app.command("import-ifc")
    def import_ifc(
        file: Annotated[Path, typer.Argument(help="The IFC file to import.")],
        scene: Annotated[str, typer.Option("--scene", help="Scene name (created when missing).")],
        lat: Annotated[float | None, typer.Option(help="Latitude of the model origin, degrees.")] = None,
        lon: Annotated[float | None, typer.Option(help="Longitude of the model origin, degrees.")] = None,
        alt: Annotated[float | None, typer.Option(help="Height of the model origin above MSL, m.")] = None,
        azimuth: Annotated[float | None, typer.Option(help="Azimuth of the model +Y axis, deg from N.")] = None,
        name: Annotated[str | None, typer.Option(help="Display name (default: file name).")] = None,
        organisation: Annotated[str, typer.Option(
            "--organisation", "-o", help="The organisation of the scene.")] = DEFAULT_ORGANISATION,
    ) -> None:
        """Import an IFC file into a scene, optionally with its georeference, and parse it."""
        from campata.services import models as model_service
        from campata.services.errors import PlatformError

        if not file.is_file():
            raise _fail(f"no such file: {file}")
        try:
            georef = model_service.explicit_georeference(lat, lon, alt, azimuth)
        except PlatformError as e:
            raise _fail(str(e)) from None
        with _platform(Settings()) as platform:
            _check_organisation(organisation)
            import_path(platform, file, scene, name=name, georeference=georef, organisation=organisation)

    @app.command("rebuild-graph")
    def rebuild_graph_command() -> None:
        """Convert again every model whose graph an older converter wrote (ifcOWL namespaces,
        property levels, GeoSPARQL features, assembly boxes), printing each one's progress."""
        from campata.services.graph_upgrade import queue_graph_upgrades

        with _platform(Settings()) as platform:
            jobs = queue_graph_upgrades(platform)
            if not jobs:
                typer.echo("every model graph is up to date")
                return
            failed = 0
            for n, job in enumerate(jobs, 1):
                model = platform.index.get_model(job.model_id or "", include_hidden=True)
                typer.echo(f"[{n}/{len(jobs)}] model {job.model_id} '{model.name if model else ''}'")
                finished = _wait_for_job(platform, job.id)
                if finished.status != "done":
                    failed += 1
                    typer.echo(f"  {finished.status}: {finished.message}", err=True)
                else:
                    typer.echo("  " + _describe(platform.index.get_model(job.model_id or "", include_hidden=True)))
            typer.echo(f"converted {len(jobs) - failed} of {len(jobs)} model(s) again")
            if failed:
                raise typer.Exit(1)

    @app.command("rebuild-index")
    def rebuild_index_command() -> None:
        """Rebuild the index (catalogue, extents, element boxes) from the graph and the lake."""
        from campata.services.rebuild import rebuild_index

        with _platform(Settings()) as platform:
            report = rebuild_index(platform)
            typer.echo(f"rebuilt the index: {report.scenes} scene(s), {report.models} model(s), "
                       f"{report.element_boxes} element boxes, {report.images} photo(s)")
