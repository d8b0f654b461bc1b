"""rf_world: floor plans, indoor radio propagation, antennas, RSS maps and the receiver service."""

from rf_world.errors import MapError, MissionError, RfWorldError
from rf_world.mission import Mission, load_mission, parse_mission

__all__ = ["MapError", "Mission", "MissionError", "RfWorldError", "load_mission", "parse_mission"]
