"""API token format and digest: pure functions, no storage.

A token reads ``cmp_<prefix>_<secret>``:

- ``prefix``: 12 characters of URL-safe base64 (72 random bits), public. It names the token in
  listings, in the CLI (``campata tokens revoke PREFIX``) and is the lookup key in the database;
- ``secret``: 43 characters of URL-safe base64 (256 random bits from :mod:`secrets`), shown once.

Only ``HMAC-SHA-256(key=server secret, message=whole token)`` is stored (RFC 2104, FIPS 180-4).
A slow password hash (Argon2, bcrypt) buys nothing here: it protects low-entropy passwords against
guessing, and a 256-bit random secret cannot be guessed. The server secret acts as a pepper, so a
copy of the database alone does not even allow checking a candidate token offline. Comparison is
constant-time (:func:`hmac.compare_digest`).

>>> token = new_token()
>>> parse_token(token) == token[4:16]
True
>>> len(token_digest(token, "pepper"))
64
>>> parse_token("Bearer nonsense") is None
True
"""

from __future__ import annotations

import hashlib
import hmac
import re
import secrets

TOKEN_SCHEME = "cmp"
PREFIX_BYTES = 9
SECRET_BYTES = 32

_TOKEN_RE = re.compile(r"^cmp_([A-Za-z0-9_-]{12})_([A-Za-z0-9_-]{43})$")


def new_token() -> str:
    """A fresh random token (72-bit public prefix, 256-bit secret)."""
    prefix = secrets.token_urlsafe(PREFIX_BYTES)
    while prefix.startswith("-"):  # `campata tokens revoke PREFIX` would read it as an option
        prefix = secrets.token_urlsafe(PREFIX_BYTES)
    secret = secrets.token_urlsafe(SECRET_BYTES)
    # token_urlsafe may yield "_" which is also our separator; the regex anchors lengths, so
    # splitting is done by position, never by "_".
    return f"{TOKEN_SCHEME}_{prefix}_{secret}"


def parse_token(token: str) -> str | None:
    """The public prefix of a well-formed token, else None."""
    match = _TOKEN_RE.match(token)
    return match.group(1) if match else None


def token_digest(token: str, pepper: str) -> str:
    """Hex HMAC-SHA-256 of the whole token keyed by the server secret."""
    return hmac.new(pepper.encode(), token.encode(), hashlib.sha256).hexdigest()


def digests_match(expected_hex: str, token: str, pepper: str) -> bool:
    """Constant-time check of a presented token against its stored digest."""
    return hmac.compare_digest(expected_hex, token_digest(token, pepper))
