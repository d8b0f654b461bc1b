"""rf_world: floor plans, indoor radio propagation, antennas, RSS maps and the receiver service."""

from rf_world.errors import MapError, MissionError, NoFoundCellError, RfWorldError
from rf_world.found import require_found
from rf_world.mission import Mission, load_mission, parse_mission

__all__ = ["MapError", "Mission", "MissionError", "NoFoundCellError", "RfWorldError",
           "load_mission", "parse_mission", "require_found"]
