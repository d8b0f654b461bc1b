"""The physical range of a received power, shared by the input boundary and the belief.

Below `RSS_MIN_DBM` lies far under the thermal noise of any band; above `RSS_MAX_DBM` is more than
a receiver next to a legal transmitter sees. A reading outside the range is not a measurement.
"""

from __future__ import annotations

__all__ = ["RSS_MAX_DBM", "RSS_MIN_DBM"]

RSS_MIN_DBM = -200.0
RSS_MAX_DBM = 40.0
