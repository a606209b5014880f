"""Sign-in for people on the pages: a user name and password give a session cookie.

- ``POST /api/auth/session`` ``{"name", "password"}`` (no token): sets the session cookie
  (:data:`~campata.auth.dependencies.SESSION_COOKIE`: HttpOnly, Secure, SameSite=Strict, Path=/)
  and the CSRF cookie (:data:`CSRF_COOKIE`: readable by the page, which sends its value back in
  the ``X-CSRF-Token`` header of every write: a double-submit the server checks against the
  session's own token); answers the user. Refused (403) when a browser sends it from another
  site's page (its ``Origin``), which could otherwise sign a visitor in to an account of the other
  site's choosing. A wrong name or password is 401 with the same message
  for both; too many failures for one name or from one address is 429 with ``Retry-After``
  (:class:`campata.auth.store.SessionPolicy`). Each failure is logged with the name and the
  address, never the password.
- ``DELETE /api/auth/session``: signs this browser out (the session ends on the server too).
- ``POST /api/auth/password`` ``{"current_password", "new_password"}``: the signed-in user's own
  change; every session of theirs ends, this one included (sign in again with the new password).

Sessions end after ``CAMPATA_SESSION_HOURS`` or ``CAMPATA_SESSION_IDLE_MINUTES`` without a request.
Programs keep using API tokens (``Authorization: Bearer``), which need no CSRF header.
"""

from __future__ import annotations

import logging

from fastapi import APIRouter, HTTPException, Request, Response, status
from pydantic import BaseModel, Field

from campata.api.routes.users import UserPublic, answers
from campata.auth.dependencies import SESSION_COOKIE, AuthStoreDep, SignedInUser, same_origin

log = logging.getLogger("campata.auth")

router = APIRouter(prefix="/api/auth", tags=["sign-in"])

CSRF_COOKIE = "campata_csrf"
"""Readable by the page (not HttpOnly): the value it sends back in ``X-CSRF-Token``."""


class SignInCreate(BaseModel):
    name: str = Field(min_length=1, max_length=200)
    password: str = Field(min_length=1, max_length=1024)


class SessionPublic(BaseModel):
    user: UserPublic
    csrf_token: str = Field(description="Send it as the X-CSRF-Token header of every write (also in the campata_csrf cookie).")
    expires_at: str


class PasswordChange(BaseModel):
    current_password: str = Field(max_length=1024)
    new_password: str = Field(max_length=1024)


def _client(request: Request) -> str:
    """The address a sign-in came from, as the server saw it (the proxy's own when behind one that
    the server is not told about)."""
    return request.client.host if request.client else "unknown"


def _clear(response: Response) -> None:
    response.delete_cookie(SESSION_COOKIE, path="/", secure=True, httponly=True, samesite="strict")
    response.delete_cookie(CSRF_COOKIE, path="/", secure=True, samesite="strict")


@router.post("/session", responses={401: {"description": "Wrong user name or password."},
                                    429: {"description": "Too many failed sign-ins; see Retry-After."}})
def create_session(body: SignInCreate, request: Request, response: Response, auth: AuthStoreDep) -> SessionPublic:
    if not same_origin(request):  # another site's page signing the browser in to an account of its choice
        raise HTTPException(status.HTTP_403_FORBIDDEN, detail="sign in from the platform's own pages")
    with answers():
        session = auth.sign_in(body.name, body.password, _client(request), log)
    max_age = int(auth.policy.lifetime.total_seconds())
    response.set_cookie(SESSION_COOKIE, session.secret, max_age=max_age, path="/", secure=True, httponly=True,
                        samesite="strict")
    response.set_cookie(CSRF_COOKIE, session.csrf, max_age=max_age, path="/", secure=True, httponly=False,
                        samesite="strict")
    response.headers["Cache-Control"] = "no-store"
    return SessionPublic(user=UserPublic.of(session.user), csrf_token=session.csrf,
                         expires_at=session.expires_at.isoformat())


@router.delete("/session", status_code=status.HTTP_204_NO_CONTENT)
def delete_session(request: Request, user: SignedInUser, auth: AuthStoreDep) -> Response:
    """Sign this browser out: its session ends on the server and both cookies are cleared."""
    secret = request.cookies.get(SESSION_COOKIE)
    if secret:
        auth.sign_out(secret)
    response = Response(status_code=status.HTTP_204_NO_CONTENT)
    _clear(response)
    return response


@router.post("/password", status_code=status.HTTP_204_NO_CONTENT,
             responses={403: {"description": "The current password is not right."},
                        429: {"description": "Too many wrong passwords; see Retry-After."},
                        422: {"description": "The new password does not meet the policy."}})
def update_password(body: PasswordChange, request: Request, user: SignedInUser, auth: AuthStoreDep) -> Response:
    """Change your own password; every browser signed in as you is signed out, this one too. A
    wrong current password counts against the sign-in limits (429 past them)."""
    with answers():
        auth.change_password(user.name, body.current_password, body.new_password, _client(request))
    log.info("user %r changed their password", user.name)
    response = Response(status_code=status.HTTP_204_NO_CONTENT)
    _clear(response)
    return response
