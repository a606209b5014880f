"""NTRIP corrections relay: the page's way to a caster.

- ``GET /api/ntrip/sourcetable?caster=host:port`` lists a caster's mountpoints (inspector role,
  a few a minute per person; every failure answers the same, so it cannot map which ports of a
  host are open).
- ``WebSocket /api/ntrip/stream`` (inspector role) relays one mountpoint's RTCM 3 to the page.

WebSocket protocol. Browsers cannot set headers on a WebSocket, so the API token travels as a
``Sec-WebSocket-Protocol`` value ``bearer.<token>`` next to ``campata.ntrip.v1`` (the protocol the
server selects): never in the URL, which access logs and proxies keep. The caster address,
mountpoint and credentials come in the first text message, also never in the URL::

    {"caster": "host:port", "mountpoint": "MOUNT", "username": "...", "password": "...",
     "version": 2, "tls": false, "gga": "$GNGGA,..."}

The server answers ``{"type": "status", "state": "streaming", ...}`` and then sends each CRC-checked
RTCM 3 frame as one binary message, unchanged. The page may send ``{"type": "gga", "sentence":
"$GNGGA,..."}`` at any time (virtual reference station casters need the rover position). Every
field that reaches the caster is checked first: the GGA sentence by its NMEA checksum
(:mod:`campata.ntrip.gga`), the mountpoint by its characters, no control character in the
credentials; a refused message is answered by the names of the wrong fields, never its text. On a
failure the server sends ``{"type": "error", "code": ..., "message": ...}`` and closes: codes
``unauthorized``, ``forbidden``, ``bad-request``, ``caster-unreachable``, ``caster-unauthorized``,
``mountpoint-unknown``, ``caster-protocol``, ``caster-disconnected``, ``caster-not-allowed``.

Which casters: any on a public address, plus those listed in ``CAMPATA_NTRIP_CASTERS``; a caster
resolving to a loopback, private, link-local or reserved address is refused unless listed, so the
relay cannot be used to reach the platform's own network. The connection goes to the very address
that passed that check (no second name lookup for a rebinding name to answer).
"""

from __future__ import annotations

import asyncio
import contextlib
import ipaddress
import json
import logging
import socket
import time
from collections import defaultdict, deque
from dataclasses import replace
from typing import Annotated, Literal

from fastapi import APIRouter, HTTPException, Query, Request, WebSocket, WebSocketDisconnect, status
from pydantic import BaseModel, Field, ValidationError, field_validator

from campata.auth.dependencies import InspectorUser, websocket_user
from campata.auth.roles import Role
from campata.auth.store import User
from campata.config import Settings
from campata.ntrip import (
    Caster,
    Credentials,
    NtripConnectionError,
    NtripError,
    NtripStream,
    fetch_sourcetable,
    open_stream,
    parse_caster,
)
from campata.ntrip.gga import checked_gga

log = logging.getLogger(__name__)

router = APIRouter(prefix="/api/ntrip", tags=["ntrip"])

SUBPROTOCOL = "campata.ntrip.v1"
TOKEN_SUBPROTOCOL_PREFIX = "bearer."
FIRST_MESSAGE_TIMEOUT_S = 10.0
"""Close codes (RFC 6455 §7.4.2: 4000-4999 are for applications)."""
CLOSE_UNAUTHORIZED = 4401
CLOSE_FORBIDDEN = 4403
CLOSE_BAD_REQUEST = 4400
CLOSE_CASTER_ERROR = 4502

SOURCETABLE_REQUESTS_PER_MINUTE = 6
"""Per person: enough to pick a mountpoint, too few to scan a network through the platform."""


class StreamPublic(BaseModel):
    mountpoint: str
    identifier: str
    format: str
    format_details: str
    nav_system: str
    network: str
    country: str
    latitude: float | None
    longitude: float | None
    nmea: bool = Field(description="The caster wants the rover's GGA sentence")
    authentication: str
    fee: bool
    bitrate: int | None


class SourceTablePublic(BaseModel):
    caster: str
    complete: bool
    streams: list[StreamPublic]


class NtripStreamRequest(BaseModel):
    """First WebSocket message: which caster and mountpoint, with what credentials."""

    caster: str = Field(min_length=1, max_length=300, description="host:port")
    mountpoint: str = Field(pattern=r"^[A-Za-z0-9_.\-]{1,100}$", description="The caster's mountpoint name.")
    username: str | None = Field(default=None, max_length=200)
    password: str | None = Field(default=None, max_length=200)
    version: Literal[1, 2] = 2
    tls: bool = False
    gga: str | None = Field(default=None, max_length=200)

    @field_validator("gga")
    @classmethod
    def _gga(cls, value: str | None) -> str | None:
        return checked_gga(value) if value else None

    @field_validator("username")
    @classmethod
    def _username(cls, value: str | None) -> str | None:
        if value is not None and (":" in value or _has_control(value)):
            raise ValueError("the user name must have no ':' and no control character")
        return value

    @field_validator("password")
    @classmethod
    def _password(cls, value: str | None) -> str | None:
        if value is not None and _has_control(value):
            raise ValueError("the password must have no control character")
        return value


def _has_control(text: str) -> bool:
    return any(ord(c) < 32 or ord(c) == 127 for c in text)


class CasterNotAllowedError(Exception):
    code = "caster-not-allowed"


async def check_caster_allowed(caster: Caster, settings: Settings) -> Caster:
    """The caster to connect to: as given when it is listed in ``CAMPATA_NTRIP_CASTERS``, else
    pinned to the public address its name resolved to now (the connection goes there, not to a
    second lookup of the name). Raises CasterNotAllowedError when any address is not public, and
    NtripConnectionError when the name does not resolve."""
    listed = {entry.strip().lower() for entry in settings.ntrip_casters.split(",") if entry.strip()}
    if f"{caster.host.lower()}:{caster.port}" in listed:
        return caster
    host = caster.host.strip("[]")
    try:
        infos = await asyncio.get_running_loop().getaddrinfo(host, caster.port, type=socket.SOCK_STREAM)
    except OSError:
        raise NtripConnectionError(f"cannot reach caster {caster}: its name does not resolve") from None
    addresses = [ipaddress.ip_address(sockaddr[0]) for *_, sockaddr in infos]
    if not addresses or not all(a.is_global for a in addresses):
        raise CasterNotAllowedError(
            f"caster {caster} is on a non-public address; list it in CAMPATA_NTRIP_CASTERS to allow it"
        )
    return replace(caster, address=str(addresses[0]))


def _caster_or_422(text: str, tls: bool = False) -> Caster:
    try:
        return parse_caster(text, tls=tls)
    except ValueError as error:
        raise HTTPException(status.HTTP_422_UNPROCESSABLE_CONTENT, detail=f"caster: {error}") from None


class _PerPersonLimit:
    """At most ``per_minute`` calls by one person in any 60 s (one process's count)."""

    def __init__(self, per_minute: int) -> None:
        self.per_minute = per_minute
        self.calls: dict[str, deque[float]] = defaultdict(deque)

    def allow(self, who: str) -> bool:
        now = time.monotonic()
        calls = self.calls[who]
        while calls and now - calls[0] > 60.0:
            calls.popleft()
        if len(calls) >= self.per_minute:
            return False
        calls.append(now)
        return True


def _sourcetable_limit(request: Request) -> _PerPersonLimit:
    """The app's own count (one per process)."""
    state = request.app.state
    if not hasattr(state, "ntrip_sourcetable_limit"):
        state.ntrip_sourcetable_limit = _PerPersonLimit(SOURCETABLE_REQUESTS_PER_MINUTE)
    return state.ntrip_sourcetable_limit


@router.get("/sourcetable", response_model=SourceTablePublic,
            responses={429: {"description": "Too many source tables asked for in the last minute."},
                       502: {"description": "No source table came from that address (for any reason)."}})
async def read_sourcetable(
    request: Request,
    user: InspectorUser,
    caster: Annotated[str, Query(description="host:port of the NTRIP caster", max_length=300)],
    version: Annotated[int, Query(ge=1, le=2, description="NTRIP version, 1 or 2")] = 2,
    tls: bool = False,
) -> SourceTablePublic:
    """The mountpoints a caster offers (its NTRIP source table)."""
    target = _caster_or_422(caster, tls)
    if not _sourcetable_limit(request).allow(user.name):
        raise HTTPException(status.HTTP_429_TOO_MANY_REQUESTS, headers={"Retry-After": "60"},
                            detail=f"at most {SOURCETABLE_REQUESTS_PER_MINUTE} source tables a minute; try again later")
    try:
        pinned = await check_caster_allowed(target, request.app.state.settings)
    except CasterNotAllowedError as error:
        raise HTTPException(status.HTTP_403_FORBIDDEN, detail=str(error)) from None
    except NtripError:
        pinned = None
    try:
        if pinned is None:
            raise NtripConnectionError("unresolved")
        table = await fetch_sourcetable(pinned, version=1 if version == 1 else 2)
    except NtripError as error:
        # One answer for a refused connection, a timeout, a closed port or a server that is no
        # caster: what went wrong goes to the log, not to whoever asked.
        log.info("ntrip: no source table from %s: %s", target, error)
        raise HTTPException(status.HTTP_502_BAD_GATEWAY, detail=f"no NTRIP source table came from {target}") from None
    return SourceTablePublic(
        caster=str(target),
        complete=table.complete,
        streams=[
            StreamPublic(
                mountpoint=s.mountpoint, identifier=s.identifier, format=s.format, format_details=s.format_details,
                nav_system=s.nav_system, network=s.network, country=s.country, latitude=s.latitude,
                longitude=s.longitude, nmea=s.nmea, authentication=s.authentication, fee=s.fee, bitrate=s.bitrate,
            )
            for s in table.streams
        ],
    )


def _offered_token(websocket: WebSocket) -> str | None:
    for value in websocket.scope.get("subprotocols", []):
        if value.startswith(TOKEN_SUBPROTOCOL_PREFIX):
            return value[len(TOKEN_SUBPROTOCOL_PREFIX):]
    return None


async def _fail(websocket: WebSocket, code: str, message: str, close_code: int) -> None:
    with contextlib.suppress(RuntimeError, WebSocketDisconnect):
        await websocket.send_text(json.dumps({"type": "error", "code": code, "message": message}))
        await websocket.close(code=close_code, reason=code)


def _authenticate(websocket: WebSocket, token: str | None) -> User | str:
    """The user, or the error code to answer with."""
    user = websocket_user(websocket, token)  # the offered token, else the page's session cookie
    if user is None:
        return "unauthorized"
    return user if user.allows(Role.INSPECTOR) else "forbidden"


@router.websocket("/stream")
async def stream_corrections(websocket: WebSocket) -> None:
    """Relays RTCM 3 frames from an NTRIP caster mountpoint to the page (protocol: module docstring)."""
    offered = websocket.scope.get("subprotocols", [])
    await websocket.accept(subprotocol=SUBPROTOCOL if SUBPROTOCOL in offered else None)
    user = _authenticate(websocket, _offered_token(websocket))
    if user == "unauthorized":
        await _fail(websocket, "unauthorized", "this needs an API token (Sec-WebSocket-Protocol 'bearer.<token>')",
                    CLOSE_UNAUTHORIZED)
        return
    if user == "forbidden":
        await _fail(websocket, "forbidden", "corrections need the inspector role or above", CLOSE_FORBIDDEN)
        return
    try:
        first = await asyncio.wait_for(websocket.receive_text(), FIRST_MESSAGE_TIMEOUT_S)
        request = NtripStreamRequest.model_validate_json(first)
        caster = parse_caster(request.caster, tls=request.tls)
    except TimeoutError:
        await _fail(websocket, "bad-request", "the first message (caster, mountpoint) did not come", CLOSE_BAD_REQUEST)
        return
    except WebSocketDisconnect:
        return
    except (ValidationError, ValueError, KeyError) as error:
        # Pydantic messages quote input values; say only which fields are wrong.
        fields = (", ".join(str(e["loc"][0]) if e["loc"] else "not a JSON object" for e in error.errors())
                  if isinstance(error, ValidationError) else str(error))
        await _fail(websocket, "bad-request", f"invalid stream request: {fields}", CLOSE_BAD_REQUEST)
        return
    try:
        caster = await check_caster_allowed(caster, websocket.app.state.settings)
    except CasterNotAllowedError as error:
        await _fail(websocket, error.code, str(error), CLOSE_FORBIDDEN)
        return
    except NtripError as error:
        await _fail(websocket, error.code, str(error), CLOSE_CASTER_ERROR)
        return
    credentials = (
        Credentials(request.username, request.password or "") if request.username is not None else None
    )
    try:
        async with open_stream(caster, request.mountpoint, credentials, version=request.version,
                               gga=request.gga) as stream:
            await websocket.send_text(json.dumps({
                "type": "status", "state": "streaming", "caster": str(caster), "mountpoint": request.mountpoint,
                "version": request.version,
            }))
            await _relay(websocket, stream)
    except WebSocketDisconnect:
        log.info("ntrip relay: the page closed the stream of %s/%s", caster, request.mountpoint)
    except NtripError as error:
        log.info("ntrip relay: %s", error)
        await _fail(websocket, error.code, str(error), CLOSE_CASTER_ERROR)


async def _relay(websocket: WebSocket, stream: NtripStream) -> None:
    """Caster frames -> page, page GGA -> caster, until either side stops."""

    async def upstream() -> None:
        while True:
            message = await websocket.receive()
            if message["type"] == "websocket.disconnect":
                raise WebSocketDisconnect(message.get("code", 1000))
            try:
                data = json.loads(message.get("text") or "")
                if data.get("type") != "gga":
                    raise ValueError("not a GGA update")
                await stream.send_gga(str(data.get("sentence", "")))
            except (ValueError, AttributeError):
                await websocket.send_text(json.dumps({"type": "warning", "message": "ignored a message that is not a GGA update"}))

    async def downstream() -> None:
        async for frame in stream.frames():
            await websocket.send_bytes(frame)

    up = asyncio.create_task(upstream())
    down = asyncio.create_task(downstream())
    try:
        done, _ = await asyncio.wait({up, down}, return_when=asyncio.FIRST_COMPLETED)
        for task in done:
            task.result()  # re-raises NtripError / WebSocketDisconnect
    finally:
        for task in (up, down):
            task.cancel()
        for task in (up, down):
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await task
