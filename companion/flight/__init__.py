"""`companion fly`: the onboard flight loop. RSS over Zenoh in, MAVLink setpoints out, MQTT.

Nothing in this package imports `rf_world`: on a real vehicle the companion sees only the
autopilot's MAVLink link and the receiver's Zenoh topic (docs/DESIGN.md section 1).
"""
