"""A real RF receiver: RSS of phones heard by a Wi-Fi adapter in monitor mode, or replayed
from a capture file, published on `sar/<uav>/rf/rss` like rf-world's emulated receiver.

It never imports `rf_world`: it runs on the vehicle, beside `companion fly`.
"""
