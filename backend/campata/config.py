"""Runtime settings, read once from the environment (prefix ``CAMPATA_``) or a ``.env`` file.

The embedded default needs no settings at all: a pyoxigraph store and a filesystem lake under
``./data``, one process, local mode. Production deployments point the graph at a SPARQL 1.1 endpoint
and the lake at an S3 API, and must replace every default secret (see :func:`check_secrets`).
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import Literal

from pydantic import Field, field_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

DEFAULT_SECRET = "campata-local-only-secret"
CHECKOUT_CLIENT_DIR = Path(__file__).resolve().parents[2] / "frontend" / "dist"
"""Vite's output in a source checkout (backend/campata/config.py -> frontend/dist)."""
MIN_SECRET_LENGTH = 32


class Settings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="CAMPATA_", env_file=".env", extra="ignore")

    mode: Literal["local", "production"] = "local"
    """``local`` allows default secrets and prints a first admin token; ``production`` refuses them."""

    data_dir: Path = Path("data")
    """Root of everything the embedded default keeps: ``graph/``, ``lake/``, ``index.sqlite``."""

    host: str = "127.0.0.1"
    port: int = 8000

    https: bool = False
    """Serve over TLS with a certificate of the platform's local CA (``campata serve --https``), for
    phones on the LAN: WebXR and Web Bluetooth need a secure context. The CA lives in ``tls_dir``."""
    https_port: int = 8443

    client_dir: Path | None = None
    """The built browser client (Vite's ``dist/``: index.html, ar.html, receiver.html, sw.js, assets/),
    served beside the API by the process that runs the scenes service. Default: the checkout's
    ``frontend/dist``."""

    basemap_url: str = ""
    """XYZ tile template of the scene browser's overview map, e.g.
    ``https://tiles.example.org/{z}/{x}/{y}.png``; empty (the default) draws a plain georeferenced
    plan that needs no network. Given to every page that asks (``GET /api/client-settings``, no
    token): a tile provider's key in it is a browser key, as visible as the tiles themselves."""
    basemap_attribution: str = ""
    """Attribution the tile provider asks for, shown on the map (plain text)."""

    cors_origins: str = ""
    """Comma-separated origins (``https://gis.example.org``) whose pages may call the API from the
    browser with a token (CORS). Empty, the default: only the platform's own pages."""

    services: str = "all"
    """Comma-separated routers this process mounts: all, or any of scenes, parser, images, sparql, ntrip."""

    # Graph store: "embedded" (pyoxigraph under data_dir/graph) or "sparql" (a SPARQL 1.1 endpoint).
    graph: Literal["embedded", "sparql"] = "embedded"
    graph_query_url: str = ""
    """SPARQL 1.1 Query endpoint, e.g. ``http://oxigraph:7878/query``."""
    graph_update_url: str = ""
    """SPARQL 1.1 Update endpoint, e.g. ``http://oxigraph:7878/update``."""
    graph_store_url: str = ""
    """SPARQL 1.1 Graph Store HTTP Protocol endpoint, e.g. ``http://oxigraph:7878/store``."""

    # Data lake: "file" (under data_dir/lake) or "s3" (any S3 API through the minio client).
    lake: Literal["file", "s3"] = "file"
    s3_endpoint: str = ""
    """host:port of the S3 API, without scheme."""
    s3_secure: bool = True
    s3_access_key: str = ""
    s3_secret_key: str = DEFAULT_SECRET
    s3_bucket: str = "campata"
    s3_region: str = "us-east-1"

    secret_key: str = DEFAULT_SECRET
    """Server secret (token pepper). Must be replaced outside local mode."""

    session_hours: float = Field(default=12.0, gt=0)
    """A person signed in on the pages stays signed in this long at most (the session cookie)."""
    session_idle_minutes: float = Field(default=120.0, gt=0)
    """... and is signed out after this long without a request."""

    max_ifc_upload_bytes: int = 1024 * 1024 * 1024
    max_image_upload_bytes: int = 64 * 1024 * 1024
    max_image_pixels: int = 80_000_000

    jobs_isolated: bool = True
    """Run the IFC converter of each background job in a child process (keeps the API responsive;
    a converter crash fails the job, not the server)."""
    job_workers: int = 1
    """Background job worker threads in a serving process."""

    ntrip_casters: str = ""
    """Comma-separated ``host:port`` the NTRIP relay may always reach. Other casters are reached
    only on public addresses: loopback, private and link-local ones are refused (no SSRF)."""

    sparql_timeout_s: float = 30.0
    sparql_result_limit: int = 100_000
    sparql_workers: int = 4
    """``/sparql`` queries answered at once, each in a worker process that is killed when the query
    overruns its time or memory limit (more wait for a free worker within their time limit)."""
    sparql_memory_limit_mb: int = 512
    """Memory one ``/sparql`` query may take beyond what its worker holds before it."""
    sparql_queries_per_user: int = 2
    """``/sparql`` queries one user may have running at once (429 past it); at most
    ``sparql_workers - 1``, so one user never holds every worker."""

    @property
    def graph_dir(self) -> Path:
        return self.data_dir / "graph"

    @property
    def lake_dir(self) -> Path:
        return self.data_dir / "lake"

    @property
    def index_path(self) -> Path:
        return self.data_dir / "index.sqlite"

    @property
    def tls_dir(self) -> Path:
        """The local CA and the server certificate of ``campata serve --https``."""
        return self.data_dir / "tls"

    @property
    def client_root(self) -> Path:
        """Where the built client is looked for (it may not be built yet)."""
        return self.client_dir if self.client_dir is not None else CHECKOUT_CLIENT_DIR

    @field_validator("basemap_url")
    @classmethod
    def _xyz_template(cls, value: str) -> str:
        """
        >>> Settings(basemap_url=" https://t.example.org/{z}/{x}/{y}.png ").basemap_url
        'https://t.example.org/{z}/{x}/{y}.png'
        >>> try:
        ...     Settings(basemap_url="https://t.example.org/tiles.png")
        ... except ValueError as e:
        ...     print(e.errors()[0]["msg"])
        Value error, CAMPATA_BASEMAP_URL must be an http(s) XYZ tile template with {z}, {x} and {y} (or {-y}), e.g. https://tiles.example.org/{z}/{x}/{y}.png
        """
        value = value.strip()
        if not value:
            return value
        if (not value.startswith(("https://", "http://")) or any(c.isspace() or ord(c) < 32 for c in value)
                or "{z}" not in value or "{x}" not in value or ("{y}" not in value and "{-y}" not in value)):
            raise ValueError("CAMPATA_BASEMAP_URL must be an http(s) XYZ tile template with {z}, {x} and {y} "
                             "(or {-y}), e.g. https://tiles.example.org/{z}/{x}/{y}.png")
        return value

    @field_validator("cors_origins")
    @classmethod
    def _origins(cls, value: str) -> str:
        """
        >>> Settings(cors_origins=" https://gis.example.org , http://localhost:3000").cors_origin_list
        ['https://gis.example.org', 'http://localhost:3000']
        >>> try:
        ...     Settings(cors_origins="*")
        ... except ValueError as e:
        ...     print(e.errors()[0]["msg"])
        Value error, CAMPATA_CORS_ORIGINS lists origins (scheme://host[:port], no path), not '*'
        """
        for origin in (o.strip() for o in value.split(",") if o.strip()):
            scheme, sep, rest = origin.partition("://")
            if origin == "*" or scheme not in ("http", "https") or not sep or not rest or "/" in rest:
                raise ValueError(f"CAMPATA_CORS_ORIGINS lists origins (scheme://host[:port], no path), not {origin!r}")
        return value

    @property
    def cors_origin_list(self) -> list[str]:
        return [o.strip() for o in self.cors_origins.split(",") if o.strip()]

    def service_enabled(self, name: str) -> bool:
        wanted = {s.strip() for s in self.services.split(",") if s.strip()}
        return "all" in wanted or name in wanted


class InsecureSettingsError(RuntimeError):
    """Raised at start-up when production mode still uses a default secret."""


def check_secrets(settings: Settings) -> None:
    """Refuse to run outside local mode with any default secret.

    >>> check_secrets(Settings(mode="local"))
    >>> check_secrets(Settings(mode="production"))
    Traceback (most recent call last):
    ...
    campata.config.InsecureSettingsError: production mode needs CAMPATA_SECRET_KEY set to a non-default value of at least 32 characters
    >>> check_secrets(Settings(mode="production", secret_key=""))
    Traceback (most recent call last):
    ...
    campata.config.InsecureSettingsError: production mode needs CAMPATA_SECRET_KEY set to a non-default value of at least 32 characters
    """
    if settings.mode == "local":
        return
    if settings.secret_key in ("", DEFAULT_SECRET) or len(settings.secret_key) < MIN_SECRET_LENGTH:
        raise InsecureSettingsError(
            f"production mode needs CAMPATA_SECRET_KEY set to a non-default value of at least {MIN_SECRET_LENGTH} characters"
        )
    if settings.lake == "s3" and settings.s3_secret_key in ("", DEFAULT_SECRET):
        raise InsecureSettingsError("production mode needs CAMPATA_S3_SECRET_KEY set to a non-default value")


@lru_cache
def get_settings() -> Settings:
    return Settings()
