"""Helpers every test area shares: free ports, waiting on conditions, the console scripts.

Tests run from whatever environment runs pytest: the project's console scripts are the ones
installed next to `sys.executable` (a venv anywhere, a system install, a container), never a
path inside the repository. Waiting is on conditions under a monotonic deadline, never on
sleeps that "let things settle".
"""

from __future__ import annotations

import asyncio
import importlib.util
import shutil
import socket
import sys
import time
from collections.abc import Awaitable, Callable
from pathlib import Path
from types import ModuleType

__all__ = ["PY", "REPO", "console_script", "free_port", "load_bench", "wait_until",
           "wait_until_async"]

REPO = Path(__file__).resolve().parents[1]
PY = sys.executable


def load_bench(name: str) -> ModuleType:
    """bench/NAME.py as a module (bench/ holds scripts, not a package)."""
    spec = importlib.util.spec_from_file_location(name, REPO / "bench" / f"{name}.py")
    if spec is None or spec.loader is None:
        raise FileNotFoundError(f"no benchmark bench/{name}.py under {REPO}")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def console_script(name: str) -> str:
    """The path of console script `name` of the environment running the tests.

    Looked up next to `sys.executable` first (a virtual environment's `bin/`), then on PATH;
    a missing script fails loudly with the environment it was looked for in.
    """
    here = Path(sys.executable).parent / name
    if here.exists():
        return str(here)
    found = shutil.which(name)
    if found is None:
        raise FileNotFoundError(f"console script {name!r} is not installed next to "
                                f"{sys.executable} nor on PATH (pip install -e '.[test]')")
    return found


def free_port(kind: int = socket.SOCK_STREAM) -> int:
    """A port the OS just had free on loopback (TCP by default, UDP with SOCK_DGRAM)."""
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def wait_until(cond: Callable[[], bool], timeout_s: float, what: str,
               poll_s: float = 0.01) -> None:
    """Poll `cond` on the monotonic clock; fail the test naming `what` on timeout."""
    deadline = time.monotonic() + timeout_s
    while not cond():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout_s:g} s waiting for {what}")
        time.sleep(poll_s)


async def wait_until_async(cond: Callable[[], bool | Awaitable[bool]], timeout_s: float,
                           what: str, poll_s: float = 0.01) -> None:
    """`wait_until` for coroutines: the event loop keeps running while we wait."""
    deadline = time.monotonic() + timeout_s
    while True:
        value = cond()
        if not isinstance(value, bool):
            value = await value
        if value:
            return
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout_s:g} s waiting for {what}")
        await asyncio.sleep(poll_s)
