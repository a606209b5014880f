"""Streams for lake tests: generated on the fly with a known hash, or failing midway."""

from __future__ import annotations

import hashlib
import io


class GeneratedStream(io.RawIOBase):
    """``size`` pseudo-random bytes made on the fly (never held whole), not seekable, hashing what
    it hands out so the test knows the expected SHA-256 independently of the lake."""

    def __init__(self, size: int, seed: int = 7) -> None:
        self.remaining = size
        self.digest = hashlib.sha256()
        self._block = hashlib.sha256(str(seed).encode()).digest() * 2048  # 64 KiB pattern
        self._counter = 0

    def readable(self) -> bool:
        return True

    def seekable(self) -> bool:
        return False

    def readinto(self, buffer) -> int:  # type: ignore[override]
        n = min(len(buffer), self.remaining, len(self._block))
        if n <= 0:
            return 0
        self._counter += 1
        chunk = bytes([self._counter % 251]) + self._block[1:n]
        buffer[:n] = chunk
        self.digest.update(chunk)
        self.remaining -= n
        return n


class FailingStream(io.RawIOBase):
    """Gives ``good`` bytes, then fails as a broken client connection would."""

    def __init__(self, good: int) -> None:
        self.left = good

    def readable(self) -> bool:
        return True

    def seekable(self) -> bool:
        return False

    def readinto(self, buffer) -> int:  # type: ignore[override]
        if self.left <= 0:
            raise ConnectionResetError("client went away")
        n = min(len(buffer), self.left)
        buffer[:n] = b"n" * n
        self.left -= n
        return n


def sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()
