"""Reading the caller's stream during a put: whole reads, SHA-256 on the way, and the caller's own
read errors kept apart from lake failures (a client that hangs up is not a lake outage)."""

from __future__ import annotations

import hashlib
from typing import BinaryIO


class SourceReadError(Exception):
    """Reading the stream given to ``put`` failed; ``original`` is what the stream raised."""

    def __init__(self, original: BaseException) -> None:
        super().__init__(str(original))
        self.original = original


class HashingReader:
    """Reads ``stream`` while computing its SHA-256 and size."""

    def __init__(self, stream: BinaryIO) -> None:
        self._stream = stream
        self.digest = hashlib.sha256()
        self.size = 0

    def read(self, size: int | None = -1) -> bytes:
        """Up to ``size`` bytes, short only at the end of the stream (the minio client asks for a
        whole part and would otherwise grow it by repeated concatenation)."""
        try:
            if size is None or size < 0:
                chunk = self._stream.read()
            else:
                buffer = bytearray()
                while len(buffer) < size:
                    piece = self._stream.read(size - len(buffer))
                    if not piece:
                        break
                    buffer += piece
                chunk = bytes(buffer)
        except Exception as error:
            raise SourceReadError(error) from error
        self.digest.update(chunk)
        self.size += len(chunk)
        return chunk
