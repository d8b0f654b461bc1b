"""BLE advertising as a second source (`rf-receiver ble:hci0`), through BlueZ with bleak (the
optional extra `uav-rf-sar[ble]`).

A phone that advertises (a contact-tracing or find-my beacon, a watch, an app in the
foreground) is heard with its RSSI and address; the readings go through the same rules,
windows and payload as Wi-Fi frames (`frames.Advert`). bleak is asyncio: one thread of its own
runs the scanner and hands each advertisement over a queue; the generator yields them with
`Tick`s of the wall clock in between. Phones rotate random private addresses (about every
15 minutes): follow one with `--mac` only for as long as it keeps its address.
"""

from __future__ import annotations

import asyncio
import queue
import threading
import time
from collections.abc import Iterator
from typing import Any

from rf_receiver.frames import Advert
from rf_receiver.sources import TICK_S, Captured, SourceError, Tick

__all__ = ["ble_adapter"]

START_TIMEOUT_S = 15.0


def ble_adapter(adapter: str, *, stop: threading.Event) -> Iterator[Captured | Tick]:
    """Live advertisements heard by a BlueZ adapter (e.g. hci0); capture time is this machine's
    clock. Raises `SourceError` at once without the extra, BlueZ or the adapter."""
    name = f"ble:{adapter}"
    try:
        from bleak import BleakScanner
    except ImportError:
        raise SourceError(name, "BLE needs the optional extra: pip install 'uav-rf-sar[ble]' "
                                "(bleak, through BlueZ)") from None
    heard: queue.Queue[Captured] = queue.Queue()
    started = threading.Event()
    failed: list[str] = []

    def on_advert(device: Any, adv: Any) -> None:
        if isinstance(adv.rssi, int | float):
            heard.put(Captured(time.time(), Advert(str(device.address), float(adv.rssi))))

    async def scan() -> None:
        try:
            scanner = BleakScanner(on_advert, bluez={"adapter": adapter})
            await scanner.start()
        except FileNotFoundError:
            failed.append("BlueZ is not reachable: no D-Bus system bus (is dbus running, and "
                          "bluetoothd?)")
        except Exception as exc:  # bleak raises BleakError, D-Bus errors, ... at start
            failed.append(f"cannot scan: {exc} (is bluetoothd running, the adapter up: "
                          f"`bluetoothctl list`, `rfkill unblock bluetooth`?)")
        finally:
            started.set()
        if failed:
            return
        try:
            while not stop.is_set():
                await asyncio.sleep(TICK_S)
        finally:
            await scanner.stop()

    thread = threading.Thread(target=asyncio.run, args=(scan(),), name="ble-scan", daemon=True)
    thread.start()
    if not started.wait(START_TIMEOUT_S):
        stop.set()
        raise SourceError(name, f"the scanner did not start within {START_TIMEOUT_S:g} s")
    if failed:
        raise SourceError(name, failed[0])
    return _drain(heard, stop, thread)


def _drain(heard: queue.Queue[Captured], stop: threading.Event,
           thread: threading.Thread) -> Iterator[Captured | Tick]:
    try:
        while not stop.is_set():
            try:
                yield heard.get(timeout=TICK_S)
            except queue.Empty:
                yield Tick(time.time())
    finally:
        stop.set()
        thread.join(5)
