# The SIL stack as containers: the same four processes and commands as `companion sil`.
#   docker compose up --build      (flies floorplan1, PX4 personality, MAVSDK backend)
#   (Debian's docker-compose v1 reads this file too: no top-level `name:`.)
# Ground station: the page http://localhost:8080/ (service `ground`, SIL_GROUND_PORT on the
# host), or subscribe to sar/uav1/# on localhost:1883 and send abort|land|rtl to sar/uav1/cmd.
# Services find each other by name on the `sil` network:
# Zenoh: rf-world listens on 7447; the autopilot and the companion connect to rf-world:7447.
# MAVLink: the autopilot sends to companion:14540 (UDP, as PX4 SITL does toward MAVSDK).
# SIL_SPEED (default 1, real time) speeds the simulated world up; SIL_FLIGHTS is where the
# companion's flight logs land (default ./flights); SIL_MQTT_PORT the broker's port on the host.
# Secured (TLS, passwords, ACL, Zenoh mutual TLS + user/password, MAVLink signing): see
# docker-compose.secure.yml.
version: "3.7"

networks:
  sil: {}

services:
  mosquitto:
    image: eclipse-mosquitto:2
    command: ["mosquitto", "-c", "/mosquitto-no-auth.conf"]
    ports: ["${SIL_MQTT_PORT:-1883}:1883"]
    networks: [sil]

  rf-world:
    build: .
    image: uav-rf-sar:latest
    command: ["rf-world", "serve", "/app/missions/floorplan1.yaml", "--uav", "uav1",
              "--zenoh-listen", "tcp/0.0.0.0:7447"]
    networks: [sil]

  autopilot:
    build: .
    image: uav-rf-sar:latest
    command: ["fake-autopilot", "/app/missions/floorplan1.yaml", "--personality", "px4",
              "--speed", "${SIL_SPEED:-1}", "--uav", "uav1",
              "--link", "udpout://companion:14540",
              "--zenoh-connect", "tcp/rf-world:7447", "--tlog", "none"]
    depends_on: [rf-world]
    networks: [sil]

  companion:
    build: .
    image: uav-rf-sar:latest
    command: ["companion", "fly", "--policy", "/app/policies/floorplan1.npz",
              "--mission", "/app/missions/floorplan1.yaml", "--link", "udpin://0.0.0.0:14540",
              "--backend", "mavsdk", "--mqtt", "mqtt://mosquitto:1883", "--uav", "uav1",
              "--zenoh-connect", "tcp/rf-world:7447", "--out", "/app/flights",
              "--connect-timeout-s", "60"]
    depends_on: [mosquitto, rf-world, autopilot]
    volumes: ["${SIL_FLIGHTS:-./flights}:/app/flights"]
    networks: [sil]

  ground:
    build: .
    image: uav-rf-sar:latest
    command: ["companion", "ground", "/app/missions/floorplan1.yaml",
              "--mqtt", "mqtt://mosquitto:1883", "--listen", "0.0.0.0:8080"]
    ports: ["${SIL_GROUND_PORT:-8080}:8080"]
    depends_on: [mosquitto]
    networks: [sil]
