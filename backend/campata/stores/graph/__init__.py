"""The knowledge graph store: :class:`GraphStore` and the factory that opens the configured one.

``settings.graph == "embedded"`` opens pyoxigraph under ``settings.graph_dir`` (the default);
``"sparql"`` talks to the SPARQL 1.1 Query/Update/Graph Store endpoints in ``settings.graph_*_url``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from .base import GraphStore, GraphStoreError

if TYPE_CHECKING:
    from campata.config import Settings


def open_graph_store(settings: Settings) -> GraphStore:
    """The graph store ``settings`` describe; the caller closes it."""
    if settings.graph == "embedded":
        from .embedded import EmbeddedGraphStore

        return EmbeddedGraphStore(settings.graph_dir)
    if settings.graph == "sparql":
        from .remote import RemoteGraphStore

        missing = [
            name
            for name, value in (
                ("CAMPATA_GRAPH_QUERY_URL", settings.graph_query_url),
                ("CAMPATA_GRAPH_UPDATE_URL", settings.graph_update_url),
                ("CAMPATA_GRAPH_STORE_URL", settings.graph_store_url),
            )
            if not value
        ]
        if missing:
            raise GraphStoreError(f"CAMPATA_GRAPH=sparql needs {', '.join(missing)}")
        return RemoteGraphStore(
            settings.graph_query_url,
            settings.graph_update_url,
            settings.graph_store_url,
            timeout_s=settings.sparql_timeout_s,
        )
    raise GraphStoreError(f"unknown graph store kind {settings.graph!r} (expected 'embedded' or 'sparql')")


__all__ = ["GraphStore", "GraphStoreError", "open_graph_store"]
