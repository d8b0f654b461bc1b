"""The MAVLink contracts both ends share: numbers, mode tables, link URLs, framing, tlogs.

`ids`: message ids, commands, results, frames, type masks and mode flags as enums. `modes`: the
PX4 and ArduCopter `custom_mode` tables and encodings. `links`: the `--link` URL forms.
`wire`: MAVLink 2 frame layout. `tlog`: the telemetry log writer. Nothing here imports
pymavlink, MAVSDK or any other package of the project.
"""
