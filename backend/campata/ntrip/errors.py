"""Typed errors of the NTRIP client. Messages name the caster and mountpoint, never credentials."""

from __future__ import annotations


class NtripError(Exception):
    """Base of every NTRIP failure; ``code`` is a stable identifier the relay sends to the page."""

    code = "ntrip-error"


class NtripConnectionError(NtripError):
    """The caster could not be reached, or closed the connection."""

    code = "caster-unreachable"


class NtripAuthError(NtripError):
    """The caster refused the credentials (HTTP 401 / "ERROR - Bad Password")."""

    code = "caster-unauthorized"


class NtripMountpointError(NtripError):
    """The caster has no such mountpoint (it answered with its source table or 404)."""

    code = "mountpoint-unknown"


class NtripProtocolError(NtripError):
    """The caster answered something that is not NTRIP."""

    code = "caster-protocol"


class NtripStreamEndedError(NtripConnectionError):
    """The caster closed a running correction stream."""

    code = "caster-disconnected"
