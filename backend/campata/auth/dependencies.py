"""FastAPI dependencies for access control: who is calling, and may they do this?

Handlers declare the role they need by the type of one parameter::

    @router.post("")
    def create_scene(body: SceneCreate, user: ManagerUser) -> ScenePublic: ...

Programs send an API token as ``Authorization: Bearer <token>`` (RFC 6750 §2.1); the pages send the
session cookie a person got by signing in (:data:`SESSION_COOKIE`), and with every write the CSRF
token of that session (:data:`CSRF_HEADER`). Answers follow RFC 6750 §3:
401 with ``WWW-Authenticate: Bearer realm="campata"`` when the token is missing, and with
``error="invalid_token"`` when it is malformed, unknown, expired or revoked; 403 with
``error="insufficient_scope"`` when the user's role is below the one required in every one of their
organisations. Which organisation's data a request may touch is decided further in
(:mod:`campata.auth.access`).

The :class:`~campata.auth.store.AuthStore` comes from ``app.state.platform.auth`` when the platform
provides one, else one is opened from ``app.state.settings`` on first use and kept on ``app.state``.
"""

from __future__ import annotations

import threading
from typing import Annotated

from fastapi import Depends, HTTPException, Request, status
from starlette.requests import HTTPConnection
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

from campata.auth.roles import Role
from campata.auth.store import AuthStore, InvalidSessionError, InvalidTokenError, User
from campata.config import Settings

__all__ = [
    "AdminUser",
    "AuthStoreDep",
    "CSRF_HEADER",
    "SESSION_COOKIE",
    "CurrentUser",
    "InspectorUser",
    "SignedInUser",
    "ManagerUser",
    "User",
    "ViewerUser",
    "bearer_scheme",
    "ensure_first_admin",
    "get_auth_store",
    "require_role",
    "same_origin",
    "websocket_user",
]

REALM = "campata"

bearer_scheme = HTTPBearer(
    auto_error=False,
    scheme_name="APIToken",
    description="A Campata API token (`campata tokens create USER`), sent as `Authorization: Bearer cmp_...`.",
)
_open_lock = threading.Lock()

_INVALID_TOKEN_MESSAGES = {
    "malformed": "the bearer token is not a Campata API token",
    "unknown": "the bearer token is not recognised",
    "expired": "the bearer token has expired",
    "revoked": "the bearer token has been revoked",
}


def get_auth_store(request: HTTPConnection) -> AuthStore:
    """The users-and-tokens store of the running app (an HTTP request's or a WebSocket's)."""
    state = request.app.state
    platform_store = getattr(getattr(state, "platform", None), "auth", None)
    if isinstance(platform_store, AuthStore):
        return platform_store
    store = getattr(state, "auth_store", None)
    if store is None:
        with _open_lock:
            store = getattr(state, "auth_store", None)
            if store is None:
                settings: Settings = state.settings
                store = AuthStore.open(settings)
                state.auth_store = store
    return store


async def _auth_store(request: HTTPConnection) -> AuthStore:
    # No I/O once the store is open: resolved on the event loop, not in the thread pool.
    return get_auth_store(request)


AuthStoreDep = Annotated[AuthStore, Depends(_auth_store)]


def _unauthorized(detail: str, error: str | None) -> HTTPException:
    challenge = f'Bearer realm="{REALM}"'
    if error is not None:
        challenge += f', error="{error}", error_description="{detail}"'
    return HTTPException(status.HTTP_401_UNAUTHORIZED, detail=detail, headers={"WWW-Authenticate": challenge})


SESSION_COOKIE = "campata_session"
"""The browser session cookie set by ``POST /api/auth/session`` (HttpOnly, Secure, SameSite=Strict)."""
CSRF_HEADER = "X-CSRF-Token"
"""The header a signed-in page sends with every write: the CSRF token its sign-in answered with."""
SAFE_METHODS = frozenset({"GET", "HEAD", "OPTIONS"})

_INVALID_SESSION_MESSAGES = {
    "unknown": "your session is not recognised: sign in again",
    "expired": "your session has expired: sign in again",
    "idle": "your session ended after a time without use: sign in again",
    "signed-out": "you have signed out: sign in again",
}


def same_origin(connection: HTTPConnection) -> bool:
    """Whether the request's ``Origin`` (when a browser sent one) names this very host."""
    origin = connection.headers.get("origin")
    if origin is None:
        return True
    from urllib.parse import urlsplit

    return urlsplit(origin).netloc.lower() == (connection.headers.get("host") or "").lower()


def session_user(connection: HTTPConnection, auth: AuthStore, *, write: bool) -> User:
    """The user of the request's session cookie; 401 when it is not valid. A ``write`` also needs
    the session's CSRF token in :data:`CSRF_HEADER` and no foreign ``Origin`` (403 otherwise)."""
    try:
        user, csrf_digest = auth.authenticate_session(connection.cookies[SESSION_COOKIE])
    except InvalidSessionError as error:
        raise _unauthorized(_INVALID_SESSION_MESSAGES[error.reason], "invalid_token") from None
    if write:
        presented = connection.headers.get(CSRF_HEADER)
        if not presented or not auth.csrf_matches(csrf_digest, presented) or not same_origin(connection):
            raise HTTPException(
                status.HTTP_403_FORBIDDEN,
                detail=f"a change made with the session cookie needs the page's {CSRF_HEADER} header "
                "(sign in again if the page lost it)")
    return user


def current_user(
    request: Request,
    credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(bearer_scheme)],
    auth: AuthStoreDep,
) -> User:
    """The user whose API token (``Authorization: Bearer``) or session cookie came with the
    request; 401 when there is none or it is not valid. The token wins when both come."""
    if credentials is None:
        if request.headers.get("authorization"):
            raise _unauthorized("the Authorization header must read 'Bearer <token>'", "invalid_request")
        if SESSION_COOKIE in request.cookies:
            return session_user(request, auth, write=request.method not in SAFE_METHODS)
        raise _unauthorized("this needs you signed in, or an API token: send 'Authorization: Bearer <token>'",
                            None)
    try:
        return auth.authenticate(credentials.credentials)
    except InvalidTokenError as error:
        raise _unauthorized(_INVALID_TOKEN_MESSAGES[error.reason], "invalid_token") from None


def websocket_user(websocket: HTTPConnection, token: str | None) -> User | None:
    """The user of a WebSocket: by the API token it offered, else by its session cookie when the
    handshake came from this very origin (no cross-site WebSocket hijacking); None when neither."""
    auth = get_auth_store(websocket)
    if token:
        try:
            return auth.authenticate(token)
        except InvalidTokenError:
            return None
    if SESSION_COOKIE in websocket.cookies and websocket.headers.get("origin") and same_origin(websocket):
        try:
            return auth.authenticate_session(websocket.cookies[SESSION_COOKIE])[0]
        except InvalidSessionError:
            return None
    return None


def require_role(required: Role):
    """A dependency giving the calling user, 403 when their role is below ``required``."""

    async def user_with_role(user: Annotated[User, Depends(current_user)]) -> User:
        if not user.allows(required):
            held = user.role.value if user.role is not None else "no role (a member of no organisation)"
            detail = f"this needs the {required.value} role or above; {user.name!r} has {held}"
            raise HTTPException(
                status.HTTP_403_FORBIDDEN,
                detail=detail,
                headers={
                    "WWW-Authenticate": f'Bearer realm="{REALM}", error="insufficient_scope", '
                    f'error_description="{detail}"'
                },
            )
        return user

    user_with_role.__name__ = f"{required.value}_user"
    user_with_role.required_role = required  # type: ignore[attr-defined]  # read by access audits
    return user_with_role


async def signed_in_user(user: Annotated[User, Depends(current_user)]) -> User:
    """Any user with a valid token or session, whatever their organisations (their own account:
    ``/api/users/me``, signing out, changing their password)."""
    return user


signed_in_user.signed_in_only = True  # type: ignore[attr-defined]  # read by access audits
SignedInUser = Annotated[User, Depends(signed_in_user)]
"""Signed in, with or without a role anywhere."""
ViewerUser = Annotated[User, Depends(require_role(Role.VIEWER))]
"""Viewer or above in at least one organisation: reads what belongs to their organisations."""
InspectorUser = Annotated[User, Depends(require_role(Role.INSPECTOR))]
"""Inspector or above: uploads models and images, records findings."""
ManagerUser = Annotated[User, Depends(require_role(Role.MANAGER))]
"""Manager or above: creates and deletes scenes."""
AdminUser = Annotated[User, Depends(require_role(Role.ADMIN))]
"""Platform admin: manages organisations, users and tokens, and reads and changes every organisation's data."""
CurrentUser = ViewerUser


def ensure_first_admin(settings: Settings, name: str = "admin") -> str | None:
    """Create user ``name`` as admin and return its first token, only when no user exists yet.

    The caller shows the token once (``campata serve`` prints it in local mode); a platform that
    already has users gets None and nothing changes.
    """
    store = AuthStore.open(settings)
    try:
        issued = store.bootstrap_admin(name)
    finally:
        store.close()
    return None if issued is None else issued.token
