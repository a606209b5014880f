"""RTCM 3 framing (RTCM 10403.3 §4): preamble 0xD3, 6 reserved zero bits, 10-bit length,
payload, CRC-24Q over everything before it. The CRC is pyrtcm's ``calc_crc24q``.

The framer is incremental: bytes arrive as the caster sends them, split anywhere; complete frames
with a good CRC come out, anything else is counted as skipped and the scan resumes one byte later,
so one corrupted frame never hides the ones after it.

>>> from pyrtcm import calc_crc24q
>>> body = bytes([0xD3, 0x00, 0x02, 0x3E, 0xD0])  # a 2-byte payload: message type 1005
>>> frame = body + calc_crc24q(body).to_bytes(3, "big")
>>> framer = Rtcm3Framer()
>>> [rtcm3_message_type(f) for f in framer.feed(b"junk" + frame[:4]) + framer.feed(frame[4:])]
[1005]
>>> framer.skipped_bytes
4
"""

from __future__ import annotations

from pyrtcm import calc_crc24q

PREAMBLE = 0xD3
MAX_PAYLOAD = 1023


def rtcm3_message_type(frame: bytes) -> int:
    """The 12-bit message number at the start of the payload (0 for an empty payload)."""
    if len(frame) < 5:
        return 0
    return (frame[3] << 4) | (frame[4] >> 4)


class Rtcm3Framer:
    """Splits a byte stream into CRC-checked RTCM 3 frames."""

    def __init__(self) -> None:
        self._buffer = bytearray()
        self.frames = 0
        self.skipped_bytes = 0

    def feed(self, data: bytes) -> list[bytes]:
        buffer = self._buffer
        buffer += data
        out: list[bytes] = []
        i = 0
        n = len(buffer)
        while i < n:
            if buffer[i] != PREAMBLE:
                j = buffer.find(PREAMBLE, i)
                j = n if j < 0 else j
                self.skipped_bytes += j - i
                i = j
                continue
            if i + 3 > n:
                break
            if buffer[i + 1] & 0xFC:
                self.skipped_bytes += 1
                i += 1
                continue
            length = ((buffer[i + 1] & 0x03) << 8) | buffer[i + 2]
            end = i + 3 + length + 3
            if end > n:
                break
            frame = bytes(buffer[i:end])
            if calc_crc24q(frame[:-3]) != int.from_bytes(frame[-3:], "big"):
                self.skipped_bytes += 1
                i += 1
                continue
            out.append(frame)
            self.frames += 1
            i = end
        del buffer[:i]
        return out

    @property
    def pending_bytes(self) -> int:
        return len(self._buffer)
