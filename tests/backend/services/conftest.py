from tests.backend.services.helpers import any_platform, make_platform, platform, viaduct_ifc  # noqa: F401
