"""The MAVLink contracts both ends share: numbers, mode tables, link URLs, framing, tlogs.

`ids`: message ids, commands, results, frames, type masks and mode flags as enums. `modes`: the
PX4 and ArduCopter `custom_mode` tables and encodings. `links`: the `--link` URL forms.
`wire`: MAVLink 2 frame layout. `tlog`: the telemetry log writer. `pose_reader`: the vehicle's
pose and heading read from an autopilot, for the receivers (the one module here that imports
pymavlink, its dialect as a codec). Nothing here imports MAVSDK or any other package of the
project.
"""
