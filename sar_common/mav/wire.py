"""MAVLink 2 framing: the few header facts both ends need to look into a raw frame.

A MAVLink 2 frame is STX (0xFD), payload length, incompat flags, compat flags, sequence,
system id, component id, a 24-bit little-endian message id, the payload, a 2-byte checksum and,
when the SIGNED incompat flag is set, a 13-byte signature.
"""

from __future__ import annotations

__all__ = [
    "HEADER_LEN",
    "INCOMPAT_SIGNED",
    "MAVLINK1_STX",
    "MAVLINK1_HEADER_LEN",
    "MAVLINK2_STX",
    "frame_len",
    "frame_msg_id",
    "mavlink1_frame_len",
]

MAVLINK2_STX = 0xFD
MAVLINK1_STX = 0xFE
MAVLINK1_HEADER_LEN = 6
HEADER_LEN = 10
CHECKSUM_LEN = 2
SIGNATURE_LEN = 13
INCOMPAT_SIGNED = 0x01


def frame_len(payload_len: int, incompat_flags: int) -> int:
    """Bytes of a whole MAVLink 2 frame with this payload length and incompat flags."""
    signed = SIGNATURE_LEN if incompat_flags & INCOMPAT_SIGNED else 0
    return HEADER_LEN + payload_len + CHECKSUM_LEN + signed


def mavlink1_frame_len(payload_len: int) -> int:
    """Bytes of a whole MAVLink 1 frame (header, payload, checksum)."""
    return MAVLINK1_HEADER_LEN + payload_len + CHECKSUM_LEN


def frame_msg_id(frame: bytes) -> int | None:
    """The message id of a MAVLink 2 frame (None: not a MAVLink 2 frame)."""
    if len(frame) < HEADER_LEN or frame[0] != MAVLINK2_STX:
        return None
    return frame[7] | frame[8] << 8 | frame[9] << 16
