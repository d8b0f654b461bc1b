"""The trajectory PNG of a SIL run, drawn again with what only the simulation knows.

The companion draws `trajectory.png` from what it saw (telemetry, its estimate, its last
belief); `companion sil` knows the truth, so it redraws the same file over it with the true
victim and the ground-truth poses the autopilot published.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from companion.flight.mcap_log import last_message
from companion.flight.mission_file import FlightMission, MissionFileError

__all__ = ["truth_trajectory"]


def truth_trajectory(mission_path: Path, run_dir: Path, flight: dict[str, Any],
                     victim_xy: tuple[float, float], trace_xy: NDArray[np.float64],
                     label: str, victims: Sequence[tuple[str, tuple[float, float]]] = ()
                     ) -> Path | None:
    """The PNG (the companion's path, else `<run_dir>/trajectory.png`), or None when the
    mission cannot be read or the flight left nothing to draw. `victims` (id, (x, y)): every
    true victim of a search for several, drawn with each declaration of the flight."""
    from companion.flight.plot import plot_trajectory

    try:
        mission = FlightMission.load(mission_path)
    except MissionFileError:
        return None
    cells = [tuple(c) for c in flight.get("cells") or [] if isinstance(c, list) and len(c) == 2]
    est = flight.get("estimate_xy")
    estimate = (float(est[0]), float(est[1])) if isinstance(est, list) and len(est) == 2 \
        else None
    mcap = flight.get("flight_mcap")
    belief = last_message(Path(mcap), "/belief_grid") if mcap else None
    plot = flight.get("plot")
    out = Path(plot) if plot else run_dir / "trajectory.png"
    where = f"victim at ({victim_xy[0]:g}, {victim_xy[1]:g})" if not victims else \
        f"{len(victims)} victims"
    title = (f"{mission.name}: {flight.get('outcome')}, {flight.get('steps')} steps, "
             f"{float(flight.get('path_m') or 0):.1f} m ({label}); {where}")
    declared = [(str(d.get("tx_id")), (float(d["position"][0]), float(d["position"][1])))
                for d in flight.get("declarations") or []
                if isinstance(d, dict) and isinstance(d.get("position"), list)
                and len(d["position"]) == 2] if victims else []
    trace = [(float(x), float(y)) for x, y in np.asarray(trace_xy).reshape(-1, 2)]
    return plot_trajectory(out, mission=mission, grid=mission.grid(), trace_xy=trace,
                           cells=cells, estimate_xy=None if victims else estimate,
                           title=title, belief=belief,
                           found_radius_m=mission.found_radius_m,
                           victim_xy=None if victims else victim_xy,
                           trace_label="flown (ground truth)", victims=victims,
                           declarations=declared,
                           home_xy=(flight.get("battery") or {}).get("home_xy"))
