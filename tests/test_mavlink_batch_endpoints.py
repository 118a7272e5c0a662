"""Vehicles' and agents' hot frames framed together are the bytes each endpoint frames alone.

Two identical sets of vehicles (and of agents) are driven through the same
ticks: one frames every message by itself (``Vehicle.controller_telemetry``,
``AgentController.frames_of``), the other as a batch
(``mavlink.batch_endpoints``). Every frame must be equal byte for byte, over
random states, estimate tails, a vehicle in failsafe, sequence numbers that
wrap (300 ticks), signed (the wall clock frozen, so that both sets sign with
the same stamps) and unsigned; and so must the counters and the state the
vehicles keep for their ground-station streams.
"""

from __future__ import annotations

import numpy as np
import pytest

from xrae_jsbsim import states as st
from xrae_jsbsim.mavlink import ChannelMap, key_from_passphrase, signing
from xrae_jsbsim.mavlink.agent import AgentController, Decision
from xrae_jsbsim.mavlink.batch_endpoints import AgentFrames, VehicleTelemetry
from xrae_jsbsim.mavlink.vehicle import Vehicle, VehicleSettings, odometry_tail
from xrae_jsbsim.plants.linear_plant import paper_operating_point
from xrae_jsbsim.sim.laws import paper_laws

KEY = key_from_passphrase("batch")
N = 6
TICKS = 300  # more than 256 frames per endpoint and link: the sequence numbers wrap


@pytest.fixture
def frozen_clock(monkeypatch: pytest.MonkeyPatch) -> None:
    """Signing stamps from simulation time only (both sets built at different wall times)."""
    monkeypatch.setattr(signing, "_wall_ticks", lambda: 0)


def _vehicles(op, key: bytes | None) -> list[Vehicle]:
    channels = ChannelMap()
    return [Vehicle(i + 1, op.controls, channels, VehicleSettings(40.0), 100.0, 23.0, key)
            for i in range(N)]


@pytest.mark.parametrize("signed", [False, True], ids=["unsigned", "signed"])
def test_vehicle_telemetry_batch_equals_one_by_one(signed: bool, frozen_clock: None) -> None:
    op = paper_operating_point(height_m=100.0)
    key = KEY if signed else None
    alone, batch = _vehicles(op, key), _vehicles(op, key)
    telemetry = VehicleTelemetry(batch)
    rng = np.random.default_rng(28)
    for v in (alone[2], batch[2]):  # vehicle 3 in failsafe: VFR_HUD reports trim throttle
        v.watchdog.update(10.0)
        assert v.watchdog.active and v.applied_controls() is v.trim_controls
    for tick in range(TICKS):
        t_s = tick / 40.0 + 1e-7 * rng.random()
        x = np.tile(op.state, (N, 1)) + rng.standard_normal((N, 12)) * [
            50, 50, 20, 2, 1, 1, 0.1, 0.1, 0.1, 0.3, 0.2, 3.2]
        x[0, st.PSI] = -1e-17 * tick  # heading at the wrap of 360 deg
        airspeed = 23.0 + rng.standard_normal(N)
        thr = rng.random(N) * 1.2 - 0.1  # beyond 0..1 too: VFR_HUD clips its percentage
        tails: list[bytes | None] = [None] * N
        if tick % 3 == 0:
            cov = rng.standard_normal((2, 6, 6))
            tails[1] = odometry_tail(cov[0], cov[1], 2)
        for v_a, v_b, th in zip(alone, batch, thr, strict=True):
            v_a.commanded[st.THROTTLE] = v_b.commanded[st.THROTTLE] = th
        want = [v.controller_telemetry(t_s, x[k], float(airspeed[k]), tails[k])
                for k, v in enumerate(alone)]
        od, hud = telemetry.frames(t_s, x, airspeed, tails)
        assert list(zip(od, hud, strict=True)) == want, f"tick {tick}"
    for a, b in zip(alone, batch, strict=True):
        assert a.stats.as_dict() == b.stats.as_dict()
        assert a.endpoint.mav.seq == b.endpoint.mav.seq == (2 * TICKS) % 256
        assert a.message(0, 1.0) is not None and a._x == b._x  # what the GCS streams read


@pytest.mark.parametrize("signed", [False, True], ids=["unsigned", "signed"])
def test_agent_frames_batch_equal_one_by_one(signed: bool, frozen_clock: None) -> None:
    op = paper_operating_point(height_m=100.0)
    laws = paper_laws(op, (-0.349, 0.349))
    channels = ChannelMap.from_limits(laws[0].limits)
    key = KEY if signed else None
    alone = [AgentController(law, channels, key) for law in laws]
    batch = [AgentController(law, channels, key) for law in laws]
    frames = AgentFrames()
    rng = np.random.default_rng(29)
    n = int(laws[0].shared_size)
    for tick in range(TICKS):
        some = [k for k in range(len(laws)) if rng.random() < 0.8]  # agents that ran
        decisions = [Decision(round(tick * 25_000 + rng.integers(0, 99)),
                              tuple(rng.uniform(-1, 1, 4).tolist()),  # type: ignore[arg-type]
                              rng.standard_normal(n) * 10.0 ** rng.integers(-3, 4))
                     for _ in some]
        want = [alone[k].frames_of(d) for k, d in zip(some, decisions, strict=True)]
        assert frames.frames([batch[k] for k in some], decisions) == want, f"tick {tick}"
    for a, b in zip(alone, batch, strict=True):
        assert a.endpoint.mav.seq == b.endpoint.mav.seq
        assert a.endpoint.link_seq == b.endpoint.link_seq
    assert frames.frames([], []) == []
