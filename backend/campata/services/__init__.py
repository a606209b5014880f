"""Use cases of the scenes service (scenes, models, uploads, catalogue), shared by the API routes
and the CLI. Typed errors in :mod:`campata.services.errors`; schemas in :mod:`campata.services.schemas`."""
