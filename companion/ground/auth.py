"""The `--secure` login of the ground page: one operator account, sessions in a cookie.

The password is compared in constant time; a login gives a random session token kept on the
server (HttpOnly, SameSite=Strict cookie, `Secure` when the page is served over TLS) that
expires after `session_s` of no use. The broker's password never goes to the browser.
"""

from __future__ import annotations

import hmac
import secrets
import time
from dataclasses import dataclass, field

__all__ = ["COOKIE", "Logins"]

COOKIE = "sar_ground_session"


@dataclass
class Logins:
    """The operator's credentials and the live sessions."""

    user: str
    password: str = field(repr=False)
    session_s: float = 8 * 3600.0
    _sessions: dict[str, float] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        if not self.user or not self.password:
            raise ValueError("the ground's login needs a user name and a password")

    def login(self, user: str, password: str) -> str | None:
        """A new session token for the right user and password, else None."""
        ok_user = hmac.compare_digest(user.encode(), self.user.encode())
        ok_password = hmac.compare_digest(password.encode(), self.password.encode())
        if not (ok_user and ok_password):
            return None
        token = secrets.token_urlsafe(32)
        self._sessions[token] = time.monotonic()
        return token

    def valid(self, token: str | None) -> bool:
        """Is this a live session? (Its idle time starts again.)"""
        if not token:
            return False
        now = time.monotonic()
        for t, seen in list(self._sessions.items()):
            if now - seen > self.session_s:
                del self._sessions[t]
        if token not in self._sessions:
            return False
        self._sessions[token] = now
        return True

    def logout(self, token: str | None) -> None:
        if token:
            self._sessions.pop(token, None)
