# The SIL stack with every link secured: MQTT over TLS with passwords and an ACL (only the
# ground user may publish sar/+/cmd), Zenoh with mutual TLS and user/password on every endpoint,
# MAVLink 2 signing on both ends (hence the pymavlink backend: the mavsdk binding cannot sign).
# Make the throwaway CA and secrets first (once per run; they stay owner-only in ./secure):
#   companion secure-files secure --for-compose
#   docker compose -f docker-compose.yml -f docker-compose.secure.yml up --build
# Ground station: mqtts://ground@localhost:8883, CA ./secure/ca.pem, password in
# ./secure/mqtt-ground.password (see ./secure/ground.json); the page http://localhost:8080/
# asks for a login: user operator, password in ./secure/ground-page.password.
version: "3.7"

services:
  mosquitto:
    command: ["mosquitto", "-c", "/secure/mosquitto.conf"]
    ports: ["${SIL_MQTTS_PORT:-8883}:8883"]
    volumes: ["${SIL_SECURE:-./secure}:/secure:ro"]

  rf-world:
    command: ["rf-world", "serve", "/app/missions/floorplan1.yaml", "--uav", "uav1",
              "--zenoh-listen", "tls/0.0.0.0:7447",
              "--zenoh-config", "/secure/zenoh-rf-world.json5"]
    volumes: ["${SIL_SECURE:-./secure}:/secure:ro"]

  autopilot:
    command: ["fake-autopilot", "/app/missions/floorplan1.yaml", "--personality", "px4",
              "--speed", "${SIL_SPEED:-1}", "--uav", "uav1",
              "--link", "udpout://companion:14540",
              "--zenoh-connect", "tls/rf-world:7447",
              "--zenoh-config", "/secure/zenoh-autopilot.json5",
              "--signing-key", "/secure/mavlink.key", "--tlog", "none"]
    volumes: ["${SIL_SECURE:-./secure}:/secure:ro"]

  companion:
    command: ["companion", "fly", "--policy", "/app/policies/floorplan1.npz",
              "--mission", "/app/missions/floorplan1.yaml", "--link", "udpin://0.0.0.0:14540",
              "--backend", "pymavlink", "--signing-key", "/secure/mavlink.key",
              "--mqtt", "mqtts://drone-uav1@mosquitto:8883",
              "--mqtt-password-file", "/secure/mqtt-drone.password",
              "--mqtt-ca", "/secure/ca.pem", "--uav", "uav1",
              "--zenoh-connect", "tls/rf-world:7447",
              "--zenoh-config", "/secure/zenoh-companion.json5",
              "--out", "/app/flights", "--connect-timeout-s", "60"]
    volumes: ["${SIL_FLIGHTS:-./flights}:/app/flights", "${SIL_SECURE:-./secure}:/secure:ro"]

  ground:
    command: ["companion", "ground", "/app/missions/floorplan1.yaml",
              "--mqtt", "mqtts://ground@mosquitto:8883",
              "--mqtt-password-file", "/secure/mqtt-ground.password",
              "--mqtt-ca", "/secure/ca.pem", "--listen", "0.0.0.0:8080",
              "--secure", "--ui-password-file", "/secure/ground-page.password"]
    volumes: ["${SIL_SECURE:-./secure}:/secure:ro"]
