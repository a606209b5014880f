from tests.backend.services.helpers import make_platform, platform, viaduct_ifc  # noqa: F401
