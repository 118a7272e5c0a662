"""The neighbour links' gate checked for a batch gives each frame's verdict of one by one.

``NeighbourGuard.check_batch`` (the content checks vectorized) against
``NeighbourGuard.check`` frame by frame, on two guards fed the same ticks:
honest vectors and every forgery of tests/hostile_neighbour.py (future
stamp, spoofed sender, 3e38, 1e39, inf, NaN, a flood), signed and not, plus
frames that are no shared vector at all (another message, another name,
0 or 59 entries, cut short, MAVLink 1, junk): the same kind for every frame,
the same tokens left, the same refusals counted.
"""

from __future__ import annotations

import math

import numpy as np
from hostile_neighbour import ATTACKS, forgeries

from xrae_jsbsim.mavlink.neighbour_guard import NeighbourGuard
from xrae_jsbsim.mavlink.protocol import AGENT_COMPID, Endpoint, mavlink2

KEY = bytes(range(32))


def _vector(sysid: int, t_s: float, data: list[float], name: bytes = b"XRAE_X",
            n: int | None = None, key: bytes | None = None) -> bytes:
    with np.errstate(over="ignore"):
        f32 = np.array(data + [0.0] * (58 - len(data)), dtype=np.float32)
    msg = mavlink2.MAVLink_debug_float_array_message(
        round(t_s * 1e6), name, len(data) if n is None else n, [float(v) for v in f32])
    return Endpoint(sysid, AGENT_COMPID, key).encode(msg, t_s)


def _tick_frames(t_s: float, rng: np.random.Generator) -> tuple[list[int], list[bytes]]:
    """(sources, frames) of one tick: honest and hostile frames of agents 1..6 mixed."""
    sources: list[int] = []
    frames: list[bytes] = []
    for agent in range(1, 7):
        x = (rng.standard_normal(8) * 10.0 ** rng.integers(-2, 8)).tolist()
        key = KEY if agent % 2 else None
        honest = _vector(agent, t_s, x, key=key)
        picks = [honest]
        if agent == 1:  # the attacker: every forgery of the hostile tests
            for fs in forgeries(honest, ATTACKS, key).values():
                picks.extend(fs[:6])
        elif agent == 2:  # frames that are no shared vector
            hb = Endpoint(2, AGENT_COMPID).encode(mavlink2.MAVLink_heartbeat_message(
                18, 8, 0, 0, 0, 3), t_s)
            v1 = bytes(mavlink2.MAVLink_heartbeat_message(18, 8, 0, 0, 0, 3).pack(
                mavlink2.MAVLink(None, 2, 191), force_mavlink1=True))
            picks += [hb, v1, honest[:9], honest[:-3], b"", bytes(rng.integers(0, 256, 40)),
                      _vector(2, t_s, x, name=b"XRAE_Y"), _vector(2, t_s, x, n=0),
                      _vector(2, t_s, x, n=59), _vector(2, t_s, [1e9, -1e9]),
                      _vector(2, t_s, [1.0000001e9]), _vector(2, t_s, [-math.inf]),
                      _vector(2, t_s + 0.025, x), _vector(2, t_s + 0.026, x)]
        for f in picks:
            sources.append(agent)
            frames.append(f)
    order = rng.permutation(len(frames))
    return [sources[k] for k in order], [frames[k] for k in order]


def test_check_batch_equals_check_frame_by_frame() -> None:
    one, batch = NeighbourGuard(40.0), NeighbourGuard(40.0)
    rng = np.random.default_rng(24)
    seen: set[str | None] = set()
    for tick in range(12):
        t_s = tick / 40.0 + (0.3 if tick > 6 else 0.0)  # a pause: the radios refill
        sources, frames = _tick_frames(t_s, rng)
        want = [one.check(s, f, t_s) for s, f in zip(sources, frames, strict=True)]
        got = batch.check_batch(sources, frames, t_s)
        assert got == want, f"tick {tick}"
        seen.update(want)
        assert batch._buckets == one._buckets
    # every kind met at least once, and honest frames passed
    assert seen == {None, "not_shared_vector", "spoofed_sender", "future_stamp", "non_finite",
                    "out_of_range", "rate_limited"}
    assert batch.check_batch([], [], 1.0) == []
