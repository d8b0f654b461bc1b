"""sar_common: the contracts the three processes share, one home each.

- `actions`: the eight actions (names, headings, grid steps, step lengths);
- `grid`: where the search grid's cells are (aligned with the take-off point);
- `yaml12`: mission YAML read with YAML 1.2 floats;
- `zenoh`: Zenoh session configuration, key names and JSON payloads;
- `mav`: MAVLink numbers, mode tables, link URLs and tlogs, shared by the fake autopilot and
  the companion's link backends;
- `logs`: logging set-up, verbose for the project's own loggers only;
- `fingerprint`: source fingerprints for caches.

It depends on nothing of rf_world, fake_autopilot or companion, so the flight path
(`companion fly`) can use it without importing the simulated world.
"""
