"""sar_common: the wire contracts shared by the three processes (Zenoh keys and payloads).

It depends on nothing of rf_world, fake_autopilot or companion, so the flight path
(`companion fly`) can use it without importing the simulated world.
"""
