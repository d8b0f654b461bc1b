"""The frame model (`rf_world.frames`): closed forms, capture, and the decode rule by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest
from rf_support import small_mission

from rf_world.frames import (
    CAPTURE_THRESHOLD_DB,
    COLLIDED,
    DECODED,
    MAX_STEP_S,
    WEAK,
    AirParams,
    AirState,
    Phone,
    StepFrames,
    advance,
    decode,
    phones_of,
    start_air,
)

QUIET = AirParams(noise_dbm=-200.0)  # noise far below every frame: collisions alone decide


def run(phones: list[Phone], mean_dbm: list[float], duration_s: float, step_s: float,
        seed: int, params: AirParams = QUIET) -> list[StepFrames]:
    """Every step of `duration_s` of air at fixed received means."""
    rng = np.random.default_rng(seed)
    state = start_air(phones, 0.0, rng)
    steps = []
    for k in range(1, int(round(duration_s / step_s)) + 1):
        state, step = advance(state, phones, k * step_s, mean_dbm, rng, params)
        steps.append(step)
    return steps


def totals(steps: list[StepFrames]) -> dict[str, np.ndarray]:
    return {f: np.sum([getattr(s, f) for s in steps], axis=0)
            for f in ("sent", "decoded", "collided", "weak")}


def exact_loss(n: int, rate: float, airtime: float) -> float:
    """Loss of a frame among n phones whose gaps are airtime + Exp (the model's arrivals):
    each other phone starts no frame in the 2 x airtime around it with probability
    (1 - x) exp(-x / (1 - x)), x = rate x airtime (stationary renewal process)."""
    x = rate * airtime
    return 1.0 - ((1.0 - x) * math.exp(-x / (1.0 - x))) ** (n - 1)


@pytest.mark.parametrize(("n", "rate"), [(21, 5.0), (11, 10.0)])
def test_equal_powers_lose_what_unslotted_aloha_loses(n: int, rate: float) -> None:
    """Differential: equal powers, no capture possible (0 dB < threshold): the loss is
    unslotted ALOHA's 1 - exp(-2 G), G the load the other phones offer (frames per airtime)."""
    airtime = 2e-3
    phones = [Phone(f"p{i}", 2.4e9, rate, airtime) for i in range(n)]
    t = totals(run(phones, [-50.0] * n, 400.0, 0.5, seed=1))
    sent = int(t["sent"].sum())
    loss = t["collided"].sum() / sent
    g = (n - 1) * rate * airtime
    assert sent == pytest.approx(n * rate * 400.0, rel=0.02)  # the mean rate is frames_per_s
    assert loss == pytest.approx(1.0 - math.exp(-2.0 * g), abs=0.015)
    assert loss == pytest.approx(exact_loss(n, rate, airtime), abs=0.012)
    assert t["decoded"].sum() + t["collided"].sum() == sent and t["weak"].sum() == 0


def test_one_phone_never_loses_a_frame() -> None:
    phone = Phone("only", 2.4e9, 200.0, 3e-3)  # 60 % duty cycle: frames nearly back to back
    steps = run([phone], [-90.0], 50.0, 0.013, seed=2, params=AirParams(noise_dbm=-105.0))
    t = totals(steps)
    assert t["sent"][0] > 9000 and t["decoded"][0] == t["sent"][0]
    assert t["collided"][0] == 0 and t["weak"][0] == 0


def test_a_much_stronger_phone_captures() -> None:
    """20 dB above the other (threshold 10 dB): the strong phone loses nothing, the weak one
    loses the frames that overlap the strong one's, as the exact form says for two phones."""
    rate, airtime = 20.0, 5e-3
    phones = [Phone("strong", 2.4e9, rate, airtime), Phone("weak", 2.4e9, rate, airtime)]
    t = totals(run(phones, [-40.0, -60.0], 300.0, 0.5, seed=3))
    assert t["collided"][0] == 0 and t["sent"][0] > 5000
    assert t["collided"][1] / t["sent"][1] == pytest.approx(exact_loss(2, rate, airtime),
                                                            abs=0.02)
    # 5 dB apart is below the threshold: both lose alike.
    t5 = totals(run(phones, [-55.0, -60.0], 300.0, 0.5, seed=3))
    lost = t5["collided"] / t5["sent"]
    assert lost[0] == pytest.approx(lost[1], abs=0.03) and lost[0] > 0.15


def test_other_channels_do_not_interfere() -> None:
    phones = [Phone("a", 2.412e9, 50.0, 5e-3), Phone("b", 2.437e9, 50.0, 5e-3)]
    t = totals(run(phones, [-50.0, -50.0], 60.0, 0.5, seed=4))
    assert t["collided"].sum() == 0 and t["sent"].sum() > 5000


def test_the_step_size_does_not_change_the_statistics() -> None:
    """Frames are decided in the step they end in, with every interferer known by then: many
    small steps lose what a few large ones do."""
    phones = [Phone(f"p{i}", 2.4e9, 10.0, 4e-3) for i in range(8)]
    small = totals(run(phones, [-50.0] * 8, 120.0, 0.02, seed=5))
    large = totals(run(phones, [-50.0] * 8, 120.0, 5.0, seed=6))
    rates = [t["collided"].sum() / t["sent"].sum() for t in (small, large)]
    assert rates[0] == pytest.approx(rates[1], abs=0.02)
    assert rates[0] == pytest.approx(exact_loss(8, 10.0, 4e-3), abs=0.02)


def frames(*rows: tuple[float, float, int, float, float]) -> dict[str, np.ndarray]:
    """Frames by hand: (start, end, source, channel, power dBm)."""
    a = np.array(rows, dtype=float)
    return {"start_s": a[:, 0], "end_s": a[:, 1], "source_": a[:, 2].astype(np.int64),
            "channel_hz": a[:, 3], "power_dbm": a[:, 4]}


def outcomes(f: dict[str, np.ndarray], noise_dbm: float = -100.0) -> list[int]:
    return list(decode(f["start_s"], f["end_s"], f["source_"], f["channel_hz"], f["power_dbm"],
                       np.ones(len(f["start_s"]), dtype=bool), noise_dbm=noise_dbm))


def test_decode_rule_by_hand() -> None:
    # Partial overlap counts in full: 1 us of overlap destroys both equal frames.
    assert outcomes(frames((0.0, 1e-3, 0, 1.0, -50), (0.999e-3, 2e-3, 1, 1.0, -50))) == \
        [COLLIDED, COLLIDED]
    # Back to back is no overlap.
    assert outcomes(frames((0.0, 1e-3, 0, 1.0, -50), (1e-3, 2e-3, 1, 1.0, -50))) == \
        [DECODED, DECODED]
    # Interferers add up: each 12 dB below passes alone, the two together (9 dB) do not.
    one = frames((0.0, 1e-3, 0, 1.0, -50), (0.5e-3, 1.5e-3, 1, 1.0, -62))
    assert outcomes(one)[0] == DECODED
    two = frames((0.0, 1e-3, 0, 1.0, -50), (0.5e-3, 1.5e-3, 1, 1.0, -62),
                 (-0.5e-3, 0.2e-3, 2, 1.0, -62))
    assert outcomes(two)[0] == COLLIDED
    # A phone's own frames, and other channels, do not interfere.
    assert outcomes(frames((0.0, 1e-3, 0, 1.0, -50), (0.5e-3, 1.5e-3, 0, 1.0, -50))) == \
        [DECODED, DECODED]
    assert outcomes(frames((0.0, 1e-3, 0, 1.0, -50), (0.5e-3, 1.5e-3, 1, 2.0, -50))) == \
        [DECODED, DECODED]
    # Exactly at the threshold over the noise decodes; below it is weak, not a collision.
    at = -100.0 + CAPTURE_THRESHOLD_DB
    assert outcomes(frames((0.0, 1e-3, 0, 1.0, at), (2e-3, 3e-3, 1, 1.0, at - 0.01))) == \
        [DECODED, WEAK]


def test_readings_are_per_id_and_null_when_not_heard() -> None:
    phones = [Phone("heard", 2.4e9, 40.0, 1e-3), Phone("far", 2.4e9, 40.0, 1e-3),
              Phone("silent", 2.4e9, 1e-3, 1e-3)]
    params = AirParams(noise_dbm=-105.0)   # sensitivity -95 dBm
    rng = np.random.default_rng(7)
    state = start_air(phones, 0.0, rng)
    state, step = advance(state, phones, 2.0, [-70.0, -99.0, -60.0], rng, params)
    got = step.readings()
    assert list(got) == ["heard", "far", "silent"]
    assert got["heard"] == -70.0          # no fading, no noise: the local mean itself
    assert got["far"] is None and step.weak[1] == step.sent[1] > 0   # below sensitivity
    assert got["silent"] is None and step.sent[2] == 0               # sent nothing
    # Time going backwards (a restarted autopilot) starts the air again.
    state2, step2 = advance(state, phones, 1.0, [-70.0, -99.0, -60.0], rng, params)
    assert isinstance(state2, AirState) and step2.sent.sum() == 0 and state2.t_s == 1.0
    # So does a gap too long to simulate frame by frame (poses stopped for an hour).
    state3, step3 = advance(state2, phones, 3600.0, [-70.0, -99.0, -60.0], rng, params)
    assert step3.sent.sum() == 0 and state3.t_s == 3600.0
    assert state3.next_start_s.min() >= 3600.0 > MAX_STEP_S


def test_seeded_and_noise_as_the_one_reading_model() -> None:
    phones = [Phone("a", 2.4e9, 30.0, 1e-3), Phone("b", 2.4e9, 30.0, 1e-3)]
    params = AirParams(noise_dbm=-105.0, fading="rayleigh", measurement_noise_db=2.0)
    one = run(phones, [-60.0, -65.0], 20.0, 0.05, seed=8, params=params)
    two = run(phones, [-60.0, -65.0], 20.0, 0.05, seed=8, params=params)
    assert [s.readings() for s in one] == [s.readings() for s in two]
    heard = [v for s in one if (v := s.readings()["a"]) is not None]
    # Rayleigh fading in dB has mean -2.51 dB (Euler's gamma x 10 / ln 10); noise adds none.
    assert np.mean(heard) == pytest.approx(-60.0 - 2.507, abs=0.6) and len(heard) > 200


def test_phones_and_params_of_a_mission() -> None:
    m = small_mission(radio={"noise_db": 1.5})
    m = m.with_changes(victims=(
        {"id": "aa:bb:cc:dd:ee:01", "position": (14.0, 11.0)},
        {"id": "phone-2", "position": (5.0, 12.0), "frequency_hz": 5.18e9,
         "traffic": {"frames_per_s": 4.0, "airtime_s": 4e-4}}))
    a, b = phones_of(m)
    assert (a.id, a.channel_hz, a.frames_per_s, a.airtime_s) == \
        ("aa:bb:cc:dd:ee:01", 2.4e9, 2.0, 1.3e-3)
    assert (b.id, b.channel_hz, b.frames_per_s, b.airtime_s) == ("phone-2", 5.18e9, 4.0, 4e-4)
    p = AirParams.of(m)
    assert p.noise_dbm == m.uav.receiver.sensitivity_dbm - CAPTURE_THRESHOLD_DB
    assert p.measurement_noise_db == 1.5
    assert phones_of(small_mission())[0].id == "phone-1"
