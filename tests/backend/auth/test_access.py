"""The access policy on the real platform app: the role x route x organisation matrix.

Reads need the viewer role, model, image and finding writes inspector, scene creation and deletion
manager, each in the organisation the data belongs to; organisations, users and backups need a
platform admin; a person's own account needs only to be signed in.

Every route of every service is checked twice: statically (the role its dependencies require) and
over HTTP, on a platform holding the demo viaduct in the default organisation and a scene of
another, by every caller there is: no token, a malformed, an expired and a revoked token, a member
of no organisation, a viewer, inspector and manager of the data's organisation, a manager of
another organisation, a platform admin, and a manager signed in with the session cookie (with and
without the CSRF header). Each answer is asserted to be exactly the one the policy gives: allowed
(anything but 401, 403, 404), 401, 403, or 404 (another organisation's data is not seen to exist).
"""

from __future__ import annotations

import re
from importlib import import_module

import pytest
from fastapi.dependencies.models import Dependant
from fastapi.routing import APIRoute

from campata.auth import Role
from campata.auth.dependencies import CSRF_HEADER
from campata.main import SERVICE_ROUTERS

from tests.backend.auth.conftest import World

PUBLIC = {("GET", "/api/health"), ("GET", "/api/client-settings"), ("POST", "/api/auth/session")}
"""Routes that answer without a token (load balancers and container health checks; the basemap the
pages draw before sign-in; signing in), besides the browser client's files: a browser loads the
pages before it has a token, and they hold no data."""

SIGNED_IN = "signed in"
OWN_ACCOUNT = {("GET", "/api/users/me"), ("DELETE", "/api/auth/session"), ("POST", "/api/auth/password")}
"""A person's own account: any signed-in user, a member of no organisation too."""

CLIENT_MODULE = "campata.api.routes.client"
CLIENT_PATHS = {route.path for route in import_module(CLIENT_MODULE).router.routes}

STRICTER: dict[tuple[str, str], Role] = {
    ("GET", "/api/ntrip/sourcetable"): Role.INSPECTOR,
    ("POST", "/api/backup"): Role.ADMIN,
    ("POST", "/api/models/{model_id}/georeference/revisions/{number}/revert"): Role.MANAGER,
}
"""Routes deliberately kept above the policy, listed so that such a choice is visible and any other
departure from the policy still fails: a caster's source table, which reaches out to any public
host, is for the inspectors who pick a mountpoint; a backup, which copies everything (users and
tokens included) into a folder of the server's machine, is for admins; undoing a correction an
inspector made in the field is a manager's decision."""

OBJECT_PARAMS = ("{scene_id}", "{model_id}", "{job_id}", "{image_id}", "{session_id}")
"""A route naming one of these answers over that object's organisation: 404 to the others."""


def _routes() -> list[tuple[str, APIRoute]]:
    modules = ["campata.api.routes.health"] + [m for modules in SERVICE_ROUTERS.values() for m in modules]
    found = []
    for module in modules:
        for route in import_module(module).router.routes:
            if isinstance(route, APIRoute):
                for method in sorted(route.methods - {"HEAD"}):
                    found.append((method, route))
    return found


ROUTES = _routes()


def required_by_policy(method: str, path: str) -> Role | str | None:
    """The role the access policy asks for ``method path`` (None: public; SIGNED_IN: any user)."""
    if (method, path) in PUBLIC or (method == "GET" and path in CLIENT_PATHS):
        return None
    if (method, path) in OWN_ACCOUNT:
        return SIGNED_IN
    if (method, path) in STRICTER:
        return STRICTER[(method, path)]
    if path.startswith(("/api/users", "/api/organisations")):
        return Role.ADMIN
    if method == "GET" or path == "/sparql":  # a SPARQL POST is a read: the endpoint is read-only
        return Role.VIEWER
    if (method, path) in {("POST", "/api/scenes"), ("DELETE", "/api/scenes/{scene_id}")}:
        return Role.MANAGER
    return Role.INSPECTOR  # model, image and finding writes


def required_by_code(dependant: Dependant) -> Role | str | None:
    """The highest role any dependency of the route requires (``require_role`` marks them; a
    dependency marked ``signed_in_only`` asks for a user without a role)."""
    roles = [dependant.call.required_role] if hasattr(dependant.call, "required_role") else []
    signed_in = getattr(dependant.call, "signed_in_only", False)
    for sub in dependant.dependencies:
        found = required_by_code(sub)
        if found == SIGNED_IN:
            signed_in = True
        elif found is not None:
            roles.append(found)
    if roles:
        return max(roles, key=lambda role: role.rank)
    return SIGNED_IN if signed_in else None


def test_the_client_files_are_only_read():
    for route in import_module(CLIENT_MODULE).router.routes:
        assert route.methods <= {"GET", "HEAD"}, route.path


def test_the_platform_has_the_routes_this_policy_is_about():
    paths = {(method, route.path) for method, route in ROUTES}
    assert {("POST", "/api/scenes"), ("DELETE", "/api/scenes/{scene_id}"), ("GET", "/api/scenes")} <= paths
    assert ("POST", "/api/scenes/{scene_id}/models") in paths
    assert ("GET", "/sparql") in paths and ("POST", "/sparql") in paths
    assert ("POST", "/api/users") in paths and ("POST", "/api/organisations") in paths
    assert PUBLIC | OWN_ACCOUNT <= paths | {("GET", p) for p in CLIENT_PATHS}


@pytest.mark.parametrize(("method", "route"), ROUTES, ids=[f"{m} {r.path}" for m, r in ROUTES])
def test_every_route_requires_the_role_the_policy_gives_it(method: str, route: APIRoute):
    assert required_by_code(route.dependant) == required_by_policy(method, route.path)


# ---- the matrix over HTTP, on the app as `campata serve` runs it -----------------------------------

INVALID = ("no token", "malformed token", "expired token", "revoked token")
MEMBERS = {"viewer": Role.VIEWER, "inspector": Role.INSPECTOR, "manager": Role.MANAGER}
ACTORS = (*INVALID, "no organisation", *MEMBERS, "other manager", "admin", "signed-in manager",
          "signed-in manager without CSRF")
"""Every caller of the world (:class:`tests.backend.auth.conftest.World`)."""


def expected(actor: str, method: str, path: str) -> str:
    """What the policy answers ``actor``: ``allowed``, ``401``, ``403`` or ``404``."""
    policy = required_by_policy(method, path)
    if policy is None:
        return "allowed"
    if actor in INVALID:
        return "401"
    if actor == "signed-in manager without CSRF" and method not in ("GET", "HEAD"):
        return "403"
    if policy == SIGNED_IN or actor == "admin":
        return "allowed"
    if policy is Role.ADMIN or actor == "no organisation":
        return "403"
    if actor == "other manager":
        return "404" if any(p in path for p in OBJECT_PARAMS) else "allowed"
    role = Role.MANAGER if actor.startswith("signed-in") else MEMBERS[actor]
    return "allowed" if role.allows(policy) else "403"


def answered(status: int) -> str:
    return str(status) if status in (401, 403, 404) else "allowed"


REMOVES = {
    ("DELETE", "/api/scenes/{scene_id}"): "scene",
    ("DELETE", "/api/models/{model_id}"): "model",
    ("DELETE", "/api/images/{image_id}"): "image",
    ("DELETE", "/api/users/{name}"): "user",
    ("DELETE", "/api/users/{name}/tokens/{prefix}"): "token",
    ("DELETE", "/api/organisations/{organisation}"): "organisation",
    ("DELETE", "/api/organisations/{organisation}/members/{name}"): "user",
}
"""Calls that remove what they name: a caller the policy lets through gets a fresh object, so the
matrix leaves the world as it found it for the next caller."""


def _url(w: World, method: str, path: str, allowed: bool) -> str:
    values = {"scene_id": w.ids["scene_id"], "model_id": w.ids["model_id"], "job_id": w.ids["job_id"],
              "image_id": w.ids["image_id"], "session_id": w.ids["session_id"], "global_id": w.ids["global_id"],
              "number": "1", "kind": "thumbnail", "name": "viewer", "organisation": "other",
              "prefix": "no-such-prefix"}
    kind = REMOVES.get((method, path))
    if allowed and kind is not None:
        if kind == "token":
            values["prefix"] = w.fresh("token")
        elif kind == "user":
            values["name"] = w.fresh("user")
            values["organisation"] = "default"
        else:
            values[{"scene": "scene_id", "model": "model_id", "image": "image_id",
                    "organisation": "organisation"}[kind]] = w.fresh(kind)
    url = re.sub(r"\{([^}]+)\}", lambda m: values[m.group(1)], path)
    assert "{" not in url, url
    return url


MATRIX = [(m, r) for m, r in ROUTES if not (m == "GET" and r.path in CLIENT_PATHS)]


@pytest.mark.parametrize(("method", "route"), MATRIX, ids=[f"{m} {r.path}" for m, r in MATRIX])
def test_each_caller_gets_exactly_what_the_policy_allows(world: World, method: str, route: APIRoute):
    got, wanted = {}, {}
    for actor in ACTORS:
        wanted[actor] = expected(actor, method, route.path)
        headers = dict(world.headers[actor])
        if (method, route.path) == ("DELETE", "/api/auth/session") and actor.startswith("signed-in"):
            cookie, csrf = world.fresh("session")  # signing out must not end the matrix's own session
            headers["Cookie"] = cookie
            if CSRF_HEADER in headers:
                headers[CSRF_HEADER] = csrf
        # No body: a route the caller may use answers 4xx for the missing input (or 2xx), never
        # 401/403/404; the token is checked before the body is read.
        answer = world.client.request(method, _url(world, method, route.path, wanted[actor] == "allowed"),
                                      headers=headers)
        world.client.cookies.clear()  # each caller brings only its own credentials
        got[actor] = answered(answer.status_code)
        if got[actor] == "401":
            assert answer.headers["www-authenticate"].startswith('Bearer realm="campata"')
    assert got == wanted


def test_a_cookie_without_its_csrf_token_reads_but_cannot_write(world: World):
    headers = world.headers["signed-in manager without CSRF"]
    assert world.client.get("/api/scenes", headers=headers).status_code == 200
    refused = world.client.post("/api/scenes", json={"name": "By a forged form"}, headers=headers)
    assert refused.status_code == 403 and CSRF_HEADER in refused.json()["detail"]
    wrong = {**headers, CSRF_HEADER: "not-the-token-of-this-session-at-all-000000"}
    assert world.client.post("/api/scenes", json={"name": "By a forged form"}, headers=wrong).status_code == 403
    foreign = {**world.headers["signed-in manager"], "Origin": "https://evil.example"}
    assert world.client.post("/api/scenes", json={"name": "By a forged form"}, headers=foreign).status_code == 403
    assert world.platform.index.find_scene_by_name("By a forged form") is None


def test_a_manager_creates_and_deletes_a_scene_an_inspector_cannot(world: World):
    client, headers = world.client, world.headers
    refused = client.post("/api/scenes", json={"name": "Ponte della Sanità"}, headers=headers["inspector"])
    assert refused.status_code == 403
    created = client.post("/api/scenes", json={"name": "Ponte della Sanità"}, headers=headers["manager"])
    assert created.status_code == 201, created.text
    scene_id = created.json()["id"]
    assert created.json()["organisation"] == "default"
    assert client.get(f"/api/scenes/{scene_id}", headers=headers["viewer"]).status_code == 200
    assert client.get(f"/api/scenes/{scene_id}", headers=headers["other manager"]).status_code == 404
    assert client.delete(f"/api/scenes/{scene_id}", headers=headers["inspector"]).status_code == 403
    assert client.delete(f"/api/scenes/{scene_id}", headers=headers["other manager"]).status_code == 404
    assert client.delete(f"/api/scenes/{scene_id}", headers=headers["manager"]).status_code == 204
    assert client.get(f"/api/scenes/{scene_id}", headers=headers["viewer"]).status_code == 404


def test_an_inspector_may_upload_to_a_scene_a_viewer_may_not(world: World):
    client, headers = world.client, world.headers
    scene_id = client.post("/api/scenes", json={"name": "Upload access"}, headers=headers["manager"]).json()["id"]
    files = {"file": ("not-a-model.ifc", b"this is not an IFC file", "application/octet-stream")}
    refused = client.post(f"/api/scenes/{scene_id}/models", files=files, headers=headers["viewer"])
    assert refused.status_code == 403
    hidden = client.post(f"/api/scenes/{scene_id}/models", files=files, headers=headers["other manager"])
    assert hidden.status_code == 404
    accepted_but_invalid = client.post(f"/api/scenes/{scene_id}/models", files=files, headers=headers["inspector"])
    assert accepted_but_invalid.status_code == 422  # judged on its content, not refused for the role
