"""Propagation engines that fill an RSS map's deterministic local mean.

`fast` is our own model (`rf_world.radio`); `sionna` is NVIDIA Sionna RT (ray launching on the
CPU), the optional extra `uav-rf-sar[sionna]`, imported only when asked for. Both yield the
local mean without shadowing, dBm [n_points, n_headings], at the map's cell centres.
"""

from __future__ import annotations

import argparse
import importlib.util
from typing import Any

from rf_world.errors import EngineError

__all__ = ["ENGINES", "SIONNA_INSTALL", "add_engine_args", "check_engine", "engine_mean_dbm",
           "engine_settings", "settings_meta", "sionna_available"]

ENGINES = ("fast", "sionna")
SIONNA_INSTALL = ("pip install 'uav-rf-sar[sionna]' (Sionna RT on the CPU also needs LLVM: "
                  "apt-get install libllvm19 on Debian)")


def sionna_available() -> bool:
    """Whether Sionna RT imports (the extra is installed and finds its LLVM)."""
    if importlib.util.find_spec("sionna") is None:
        return False
    try:
        import sionna.rt  # noqa: F401
    except Exception:  # noqa: BLE001 - a missing libLLVM surfaces as several error types
        return False
    return True


def check_engine(engine: str) -> None:
    """Refuse an unknown engine, or `sionna` when the extra is not usable, saying why."""
    if engine not in ENGINES:
        raise EngineError(engine, f"unknown (choose one of {', '.join(ENGINES)})")
    if engine == "sionna":
        if importlib.util.find_spec("sionna") is None:
            raise EngineError(engine, f"Sionna RT is not installed: {SIONNA_INSTALL}")
        try:
            import sionna.rt  # noqa: F401
        except Exception as exc:  # noqa: BLE001
            raise EngineError(engine, f"Sionna RT does not load ({exc}); {SIONNA_INSTALL}"
                              ) from exc


def settings_meta(engine: str, settings: Any = None) -> dict[str, Any]:
    """The engine's part of a map's `meta`: its name and, for Sionna, its settings."""
    if engine == "fast":
        return {"engine": "fast"}
    from rf_world.engines.sionna_engine import SionnaSettings

    s = settings if settings is not None else SionnaSettings()
    return {"engine": engine, "engine_settings": s.to_meta(), "engine_key": s.key()}


def engine_mean_dbm(engine: str, mission: Any, settings: Any = None,
                    cache_dir: Any = None) -> Any:
    """The deterministic local mean (dBm) [ny * nx, H] of an engine other than "fast" on the
    mission's grid (row-major cell centres, the headings of its receiver), for its first
    victim alone (`Mission.single_victim`: a one-victim mission is itself)."""
    check_engine(engine)
    from pathlib import Path

    if not mission.one_victim_form:
        mission = mission.single_victim(0)

    from rf_world.engines.sionna_engine import grid_mean_dbm

    return grid_mean_dbm(mission, settings, cache_dir=Path(cache_dir) if cache_dir else None)


def add_engine_args(p: argparse.ArgumentParser) -> None:
    """--engine and the Sionna RT settings (shared by `map` and `serve`)."""
    p.add_argument("--engine", choices=ENGINES, default="fast",
                   help="propagation engine: fast (ours, default) or sionna (Sionna RT, the "
                        "optional extra: pip install 'uav-rf-sar[sionna]' and, on Debian, "
                        "apt-get install libllvm19)")
    p.add_argument("--sionna-rays", type=float, default=None, metavar="N",
                   help="Sionna: rays per map and polarisation (default 4e6)")
    p.add_argument("--sionna-depth", type=int, default=None, metavar="D",
                   help="Sionna: interactions per ray (default 6)")
    p.add_argument("--sionna-diffraction", action="store_true",
                   help="Sionna: first-order diffraction at wedges and wall edges")


def engine_settings(args: argparse.Namespace) -> Any:
    """The `SionnaSettings` the flags ask for (None for the fast engine). Checks that the
    engine is usable (`EngineError` with the install hint otherwise)."""
    check_engine(args.engine)
    if args.engine == "fast":
        return None
    from rf_world.engines.sionna_engine import SionnaSettings

    kw: dict[str, Any] = {"diffraction": bool(args.sionna_diffraction)}
    if args.sionna_rays is not None:
        kw["rays"] = int(args.sionna_rays)
    if args.sionna_depth is not None:
        kw["max_depth"] = int(args.sionna_depth)
    try:
        return SionnaSettings(**kw)
    except ValueError as exc:
        raise EngineError(args.engine, str(exc)) from exc
