# The SIL stack as containers: the same four processes and commands as `companion sil`.
#   docker compose up --build      (flies floorplan1, PX4 personality, MAVSDK backend)
# Ground station: subscribe to sar/uav1/# on localhost:1883; send abort|land|rtl to sar/uav1/cmd.
# Zenoh: rf-world listens on 7447; the autopilot and the companion connect to it.
# MAVLink: the autopilot sends to the companion's UDP 14540 (as PX4 SITL does); the fake
# autopilot takes IP addresses only, hence the fixed addresses on the `sil` network.
name: uav-rf-sar

networks:
  sil:
    ipam:
      config:
        - subnet: 172.28.0.0/24

services:
  mosquitto:
    image: eclipse-mosquitto:2
    command: ["mosquitto", "-c", "/mosquitto-no-auth.conf"]
    ports: ["1883:1883"]
    networks:
      sil: {ipv4_address: 172.28.0.10}

  rf-world:
    build: .
    image: uav-rf-sar:latest
    command: ["rf-world", "serve", "/app/missions/floorplan1.yaml", "--uav", "uav1",
              "--zenoh-listen", "tcp/0.0.0.0:7447"]
    networks:
      sil: {ipv4_address: 172.28.0.11}

  autopilot:
    build: .
    image: uav-rf-sar:latest
    command: ["fake-autopilot", "/app/missions/floorplan1.yaml", "--personality", "px4",
              "--speed", "1", "--uav", "uav1", "--link", "udpout://172.28.0.13:14540",
              "--zenoh-connect", "tcp/172.28.0.11:7447", "--tlog", "none"]
    depends_on: [rf-world]
    networks:
      sil: {ipv4_address: 172.28.0.12}

  companion:
    build: .
    image: uav-rf-sar:latest
    command: ["companion", "fly", "--policy", "/app/policies/floorplan1.npz",
              "--mission", "/app/missions/floorplan1.yaml", "--link", "udpin://0.0.0.0:14540",
              "--backend", "mavsdk", "--mqtt", "mqtt://172.28.0.10:1883", "--uav", "uav1",
              "--zenoh-connect", "tcp/172.28.0.11:7447", "--out", "/app/flights",
              "--connect-timeout-s", "60"]
    depends_on: [mosquitto, rf-world, autopilot]
    volumes: ["./flights:/app/flights"]
    networks:
      sil: {ipv4_address: 172.28.0.13}
