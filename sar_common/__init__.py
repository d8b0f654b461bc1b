"""sar_common: the wire contracts shared by the three processes.

`zenoh`: Zenoh keys and payloads. `mav`: MAVLink numbers, mode tables, link URLs and tlogs,
shared by the fake autopilot and the companion's link backends. `fingerprint`: cache keys of
source code. It depends on nothing of rf_world, fake_autopilot or companion, so the flight path
(`companion fly`) can use it without importing the simulated world.
"""
