# One image for the three project processes (rf-world, fake-autopilot, companion); the broker
# is the stock eclipse-mosquitto image. Build: docker compose build. Run: docker compose up.
# Where Docker Hub cannot be reached, docker/base-images.sh builds both base images from
# Debian packages (debootstrap), so this file must work on the stock python:3.11-slim and on
# Debian's python3 alike: the project goes into a virtual environment of its own.
# Few layers on purpose: with the vfs storage driver (CI) every layer is a full copy.
FROM python:3.11-slim

ENV PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    NUMBA_CACHE_DIR=/app/.numba-cache \
    XDG_CACHE_HOME=/app/.cache \
    PATH=/opt/venv/bin:$PATH
# MAVLink (companion side, PX4 offboard API port), Zenoh (rf-world listens), the ground page.
EXPOSE 14540/udp 7447/tcp 8080/tcp
WORKDIR /app

# Dependencies first (a layer that survives source edits), then the project itself. The
# build system's own requirements (setuptools) go into this layer too, so that installing the
# project below needs no isolated build environment, which pip would fetch from PyPI on every
# source edit (about 10 s).
COPY pyproject.toml README.md ./
RUN python3 -m venv /opt/venv \
 && python3 -c "import tomllib; d = tomllib.load(open('pyproject.toml', 'rb')); \
print('\n'.join(d['project']['dependencies'] + d['build-system']['requires']))" \
    > /tmp/requirements.txt \
 && pip install -q -r /tmp/requirements.txt && rm /tmp/requirements.txt

# The packages and missions (.dockerignore keeps tests, docs and local state out). Train the
# policy the compose file flies at build time, so the companion starts flying at once (same
# command a user types; deterministic under the mission's training seed); others: run
# `companion train` in a container, or mount a policies directory.
COPY . .
RUN pip install -q --no-deps --no-build-isolation . \
 && mkdir -p policies \
 && companion train missions/floorplan1.yaml --out policies/floorplan1.npz --no-progress

