# One image for the three project processes (rf-world, fake-autopilot, companion); the broker
# is the stock eclipse-mosquitto image. Build: docker compose build. Run: docker compose up.
FROM python:3.11-slim

ENV PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    NUMBA_CACHE_DIR=/app/.numba-cache \
    XDG_CACHE_HOME=/app/.cache

WORKDIR /app
COPY pyproject.toml README.md ./
COPY sar_common sar_common
COPY rf_world rf_world
COPY fake_autopilot fake_autopilot
COPY companion companion
RUN pip install .
COPY missions missions

# Train the policies at build time, so the companion starts flying at once (same command a
# user types; deterministic under the mission's training seed).
RUN mkdir -p policies \
 && companion train missions/floorplan1.yaml --out policies/floorplan1.npz --no-progress \
 && companion train missions/floorplan2.yaml --out policies/floorplan2.npz --no-progress

# MAVLink (companion side, PX4 offboard API port) and Zenoh (rf-world listens).
EXPOSE 14540/udp 7447/tcp
