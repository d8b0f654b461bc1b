"""MAVLink 2 message signing (the MAVLink "Message signing" specification), shared by both ends.

A signed frame carries, after its checksum, a 13-byte signature block: the link id (1 byte), a
48-bit timestamp in units of 10 microseconds since 2015-01-01 00:00 UTC, and the first 6 bytes
of SHA-256(secret key + every frame byte before those 6). The secret key is 32 bytes.

`Verifier` is the receiving side's rule, pure and with its refusals named:
- `unsigned`: no signature block;
- `bad_signature`: the signature does not match the key (the sender does not hold it, or the
  frame was altered);
- `replay`: a correctly signed frame whose timestamp is not newer than the last one accepted on
  its stream (link id, system id, component id), or, on a stream not seen before, more than
  one minute older than the local timestamp (the specification's rule for new streams).

Unlike pymavlink's own check, the signature is verified before the timestamp is looked at, so
a forged frame with a timestamp far in the future cannot lock a stream out. Sending is left to
pymavlink's encoder (`MAVLink.signing`); `outgoing_timestamp` keeps its clock current.
"""

from __future__ import annotations

import hashlib
import hmac
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import StrEnum
from pathlib import Path

from sar_common.mav.wire import HEADER_LEN, INCOMPAT_SIGNED, MAVLINK2_STX, SIGNATURE_LEN

__all__ = ["KEY_LEN", "Refusal", "SigningKey", "SigningKeyError", "Verifier", "sign_tail",
           "timestamp_now"]

KEY_LEN = 32
EPOCH_2015_S = 1420070400          # 2015-01-01T00:00:00Z
NEW_STREAM_WINDOW = 60 * 100_000   # one minute in 10 us units
_TS_MAX = (1 << 48) - 1


class Refusal(StrEnum):
    UNSIGNED = "unsigned"
    BAD_SIGNATURE = "bad_signature"
    REPLAY = "replay"


class SigningKeyError(ValueError):
    """A `--signing-key` file that cannot be used: names the file and what is wrong."""

    def __init__(self, path: Path, problem: str) -> None:
        self.path = path
        self.problem = problem
        super().__init__(f"--signing-key {path}: {problem}")


def timestamp_now(clock: Callable[[], float] = time.time) -> int:
    """The MAVLink signing timestamp of now: 10 us units since 2015-01-01 UTC."""
    return max(0, int((clock() - EPOCH_2015_S) * 100_000)) & _TS_MAX


@dataclass(frozen=True, repr=False)
class SigningKey:
    """A 32-byte MAVLink 2 secret. Its `repr` never shows the secret."""

    secret: bytes

    def __post_init__(self) -> None:
        if len(self.secret) != KEY_LEN:
            raise ValueError(f"a MAVLink signing key is {KEY_LEN} bytes, got {len(self.secret)}")

    def __repr__(self) -> str:
        return f"SigningKey(sha256:{hashlib.sha256(self.secret).hexdigest()[:8]}...)"

    @property
    def fingerprint(self) -> str:
        """A short public name for the key (the first 8 hex digits of its SHA-256)."""
        return hashlib.sha256(self.secret).hexdigest()[:8]

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> SigningKey:
        """The key in file `path`: exactly 32 raw bytes, or 64 hexadecimal digits (a trailing
        newline allowed). Raises `SigningKeyError` naming the file."""
        p = Path(path)
        try:
            data = p.read_bytes()
        except OSError as exc:
            raise SigningKeyError(p, exc.strerror or str(exc)) from exc
        if len(data) == KEY_LEN:
            return cls(data)
        text = data.strip()
        if len(text) == 2 * KEY_LEN:
            try:
                return cls(bytes.fromhex(text.decode("ascii")))
            except (UnicodeDecodeError, ValueError):
                pass
        raise SigningKeyError(p, f"expected {KEY_LEN} raw bytes or {2 * KEY_LEN} hex digits, "
                                 f"got {len(data)} bytes")

    @classmethod
    def generate(cls) -> SigningKey:
        return cls(os.urandom(KEY_LEN))

    def write(self, path: str | os.PathLike[str]) -> Path:
        """Write the raw 32 bytes to `path`, readable by the owner only."""
        p = Path(path)
        fd = os.open(p, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
        with os.fdopen(fd, "wb") as f:
            f.write(self.secret)
        return p


def sign_tail(key: SigningKey, signed_part: bytes) -> bytes:
    """The 6 signature bytes over `signed_part` (header .. checksum, link id, timestamp)."""
    return hashlib.sha256(key.secret + signed_part).digest()[:6]


def _timestamp(frame: bytes) -> tuple[int, int]:
    block = frame[-SIGNATURE_LEN:]
    return block[0], int.from_bytes(block[1:7], "little")


@dataclass
class Verifier:
    """Accepts only frames signed with `key`, each newer than the last on its stream.

    `clock` gives the local signing timestamp (for the new-stream window); `streams` holds the
    last accepted timestamp per (link id, system id, component id).
    """

    key: SigningKey
    clock: Callable[[], int] = timestamp_now
    streams: dict[tuple[int, int, int], int] = field(default_factory=dict)
    newest: int = 0

    def check(self, frame: bytes) -> Refusal | None:
        """None if `frame` (one whole MAVLink 2 frame) is accepted, else why not. An accepted
        frame advances its stream, so the same frame is refused the second time."""
        if (len(frame) < HEADER_LEN + SIGNATURE_LEN or frame[0] != MAVLINK2_STX
                or not frame[2] & INCOMPAT_SIGNED):
            return Refusal.UNSIGNED
        expected = sign_tail(self.key, frame[:-6])
        if not hmac.compare_digest(expected, frame[-6:]):
            return Refusal.BAD_SIGNATURE
        link_id, ts = _timestamp(frame)
        stream = (link_id, frame[5], frame[6])
        last = self.streams.get(stream)
        if last is not None:
            if ts <= last:
                return Refusal.REPLAY
        elif ts + NEW_STREAM_WINDOW < max(self.clock(), self.newest):
            return Refusal.REPLAY
        self.streams[stream] = ts
        self.newest = max(self.newest, ts)
        return None
