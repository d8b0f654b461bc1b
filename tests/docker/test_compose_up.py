"""docker-compose.yml for real: base images from Debian packages (no Docker Hub), the project
image built, `up` until the companion exits, which must be 0: the victim found. Then the same
with docker-compose.secure.yml over it (TLS, passwords and ACL, Zenoh mutual TLS and
user/password, MAVLink signing).

Needs root, debootstrap and a running Docker engine (`.ci/run` starts `dockerd` on overlay2,
else vfs, which copies the whole image per layer and per container: about 2 minutes more);
skipped without an engine, except under CI, where that is a failure.
The world runs at SIL_SPEED 20 (as `companion sil`) so the flights take seconds, not minutes;
the times of each part are printed (pytest -s) and written to $SAR_DOCKER_TIMES if set.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from testkit import REPO, console_script, free_port

pytestmark = [pytest.mark.slow, pytest.mark.timeout(1800)]
TIMES: dict[str, float] = {}


def compose_cmd() -> list[str]:
    if shutil.which("docker-compose"):
        return ["docker-compose"]
    return ["docker", "compose"]


def docker_ready() -> bool:
    if shutil.which("docker") is None:
        return False
    return subprocess.run(["docker", "info"], capture_output=True, timeout=60).returncode == 0


def timed(name: str, cmd: list[str], *, env: dict[str, str] | None = None,
          timeout_s: float = 900) -> subprocess.CompletedProcess[str]:
    t0 = time.monotonic()
    out = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=timeout_s,
                         env={**os.environ, **(env or {})})
    TIMES[name] = round(time.monotonic() - t0, 1)
    print(f"{name}: {TIMES[name]} s (exit {out.returncode})", flush=True)
    return out


@pytest.fixture(scope="module")
def images() -> Iterator[None]:
    if not docker_ready():
        if os.environ.get("CI"):
            pytest.fail("no Docker engine under CI: .ci/run must start dockerd")
        pytest.skip("no Docker engine (dockerd as root; .ci/run starts one)")
    out = timed("base images (debootstrap, cached tarball, docker import)",
                ["bash", str(REPO / "docker" / "base-images.sh")])
    assert out.returncode == 0, out.stderr[-3000:]
    out = timed("project image build", [*compose_cmd(), "-p", "sarbuild", "build"])
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    yield
    report = os.environ.get("SAR_DOCKER_TIMES")
    if report:
        Path(report).write_text(json.dumps(TIMES, indent=2))


def up(project: str, files: list[str], env: dict[str, str], name: str) -> None:
    base = [*compose_cmd(), "-p", project, *[a for f in files for a in ("-f", f)]]
    try:
        out = timed(name, [*base, "up", "--abort-on-container-exit", "--exit-code-from",
                           "companion"], env=env, timeout_s=900)
        assert out.returncode == 0, out.stdout[-5000:] + out.stderr[-3000:]   # 0: found
    finally:
        subprocess.run([*base, "down", "-v", "--remove-orphans", "-t", "5"], cwd=REPO,
                       capture_output=True, timeout=300, env={**os.environ, **env})


def test_compose_up_finds_the_victim(images: None, tmp_path: Path) -> None:
    env = {"SIL_SPEED": "20", "SIL_FLIGHTS": str(tmp_path / "flights"),
           "SIL_MQTT_PORT": str(free_port()),
           "SIL_GROUND_PORT": str(free_port())}
    up(f"sar{os.getpid()}", ["docker-compose.yml"], env, "compose up, floorplan1 (plain)")
    assert list((tmp_path / "flights").glob("*/flight.jsonl"))


def test_secure_compose_up_finds_the_victim(images: None, tmp_path: Path) -> None:
    secure = tmp_path / "secure"
    made = subprocess.run([console_script("companion"), "secure-files", str(secure),
                           "--for-compose"], capture_output=True, text=True, timeout=120)
    assert made.returncode == 0, made.stderr
    env = {"SIL_SPEED": "20", "SIL_FLIGHTS": str(tmp_path / "flights"),
           "SIL_SECURE": str(secure), "SIL_MQTT_PORT": str(free_port()),
           "SIL_GROUND_PORT": str(free_port()),
           "SIL_MQTTS_PORT": str(free_port())}
    up(f"sars{os.getpid()}", ["docker-compose.yml", "docker-compose.secure.yml"], env,
       "compose up, floorplan1 (secure)")
    assert list((tmp_path / "flights").glob("*/flight.jsonl"))
