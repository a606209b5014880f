"""Object keys of the data lake: one validation shared by every lake implementation.

A key is a relative POSIX path of ASCII letters, digits and ``- _ . ~ + = @ ,`` separated by single
slashes, such as ``models/3f2a/source.ifc``. No segment is empty or starts with a dot (so no ``.``,
``..`` or hidden names), and there is no leading or trailing slash, backslash, NUL or other control
character. The same key is then a safe file path under the filesystem lake's root and a plain S3 key.
"""

from __future__ import annotations

import re

MAX_KEY_BYTES = 1024
"""S3's limit on key length (UTF-8 bytes); keys here are ASCII, so characters."""

MAX_SEGMENT_CHARS = 255
"""The usual filesystem limit on one path component."""

_SEGMENT = re.compile(r"[A-Za-z0-9_~+=@,\-][A-Za-z0-9_~+=@,.\-]*")


def validate_key(key: str) -> str:
    """Return ``key`` unchanged if it is a valid object key, else raise ``ValueError`` saying why.

    >>> validate_key("models/3f2a/source.ifc")
    'models/3f2a/source.ifc'
    >>> validate_key("models/../secret")
    Traceback (most recent call last):
    ...
    ValueError: invalid object key 'models/../secret': segment '..' starts with a dot
    """
    if not isinstance(key, str):
        raise ValueError(f"invalid object key {key!r}: not a string")
    _check_text(key, key)
    if not key:
        raise ValueError("invalid object key '': empty")
    for segment in key.split("/"):
        _check_segment(key, segment)
    return key


def validate_prefix(prefix: str) -> str:
    """Return ``prefix`` if it can start a valid key (``""``, ``"models/"``, ``"models/3f"``), else
    raise ``ValueError``.

    >>> validate_prefix("models/"), validate_prefix("")
    ('models/', '')
    """
    if not isinstance(prefix, str):
        raise ValueError(f"invalid key prefix {prefix!r}: not a string")
    _check_text(prefix, prefix)
    if not prefix:
        return prefix
    segments = prefix.split("/")
    for segment in segments[:-1]:
        _check_segment(prefix, segment)
    if segments[-1]:
        _check_segment(prefix, segments[-1])
    return prefix


# RFC 9110 §8.3.1: media-type = type "/" subtype parameters; tokens of RFC 9110 §5.6.2 tchar.
_TOKEN = r"[!#$%&'*+.^_`|~0-9A-Za-z-]+"
_MEDIA_TYPE = re.compile(
    rf"{_TOKEN}/{_TOKEN}(?:[ \t]*;[ \t]*{_TOKEN}=(?:{_TOKEN}|\"[^\"\\\x00-\x1f\x7f]*\"))*"
)


def validate_content_type(content_type: str) -> str:
    r"""Return ``content_type`` if it is a media type (``image/jpeg``, ``text/plain; charset=utf-8``),
    else raise ``ValueError``: it goes into an HTTP header of the S3 lake and of downloads.

    >>> validate_content_type("application/x-step")
    'application/x-step'
    >>> validate_content_type("text/html\r\nX-Injected: 1")
    Traceback (most recent call last):
    ...
    ValueError: invalid content type 'text/html\r\nX-Injected: 1': expected type/subtype[; name=value]
    """
    if not isinstance(content_type, str) or len(content_type) > 255 or not _MEDIA_TYPE.fullmatch(content_type):
        raise ValueError(f"invalid content type {content_type!r}: expected type/subtype[; name=value]")
    return content_type


def _check_text(key: str, text: str) -> None:
    if len(text) > MAX_KEY_BYTES:
        raise ValueError(f"invalid object key {key[:40]!r}...: longer than {MAX_KEY_BYTES} characters")
    for char in text:
        if char == "\\":
            raise ValueError(f"invalid object key {key!r}: backslash (use '/' between segments)")
        if char == "\0" or ord(char) < 0x20 or ord(char) == 0x7F:
            raise ValueError(f"invalid object key {key!r}: control character {char!r}")
    if text.startswith("/"):
        raise ValueError(f"invalid object key {key!r}: absolute (starts with '/')")


def _check_segment(key: str, segment: str) -> None:
    if not segment:
        raise ValueError(f"invalid object key {key!r}: empty segment (leading, trailing or double '/')")
    if segment.startswith("."):
        raise ValueError(f"invalid object key {key!r}: segment {segment!r} starts with a dot")
    if len(segment) > MAX_SEGMENT_CHARS:
        raise ValueError(f"invalid object key {key!r}: segment longer than {MAX_SEGMENT_CHARS} characters")
    if not _SEGMENT.fullmatch(segment):
        bad = sorted({c for c in segment if not re.fullmatch(r"[A-Za-z0-9_~+=@,.\-]", c)})
        raise ValueError(f"invalid object key {key!r}: characters {''.join(bad)!r} are not allowed")
