"""How cheap can the MAVLink path of issue 5 be in CPython? Floors, measured beside the direct run.

benchmarks/bench_mavlink.py divides the 4-agent paper scenario through
MAVLink by the same run with direct calls (target: at most 1.3). The target
therefore allows the MAVLink path an extra 0.3 of the direct run's cost per
agent-tick (one agent's share of one control tick). This benchmark measures,
in one process and side by side:

1. ``direct``: the direct run's cost per agent-tick (the plant, the laws, the
   records; benchmarks/bench_mavlink.py's direct run) and the allowance, 0.3 of it.
2. ``framing``: the bare framing work of one agent-tick in flat code: ODOMETRY
   and VFR_HUD packed (header and payload by one struct each) and checked
   (CRC-16/MCRF4XX with pymavlink's crc_extra, values unpacked),
   SET_ACTUATOR_CONTROL_TARGET and DEBUG_FLOAT_ARRAY the same. No network,
   no validation, no counters, no dispatch.
3. ``lean pipeline``: ``framing`` plus the least of what issue 5 requires
   around it: every frame is a datagram through a per-link network (a list,
   per-link sent/delivered counters), handed to the receiving endpoint, which
   checks magic, flags, length, id and CRC, dispatches by id and checks target,
   channel ranges, finiteness and time stamps; a neighbour vector is decoded
   once for all its receivers. Still left out: signing, counters of each
   rejection, the failsafe timer, the ground station, exception guards and
   the law's glue. It is a lower bound for any design that keeps one frame
   per datagram, not an implementation.
4. ``per frame, compiled``: one ODOMETRY check (CRC and three values) compiled
   with numba, against the same check in Python (struct + fastcrc): what a
   compiled codec would save per frame.

Run: ``python benchmarks/bench_mavlink_floor.py [--repeat 5]``.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # as in bench_mavlink.py

import argparse  # noqa: E402
import math  # noqa: E402
import struct  # noqa: E402
import time  # noqa: E402
import timeit  # noqa: E402
from collections.abc import Callable  # noqa: E402
from typing import Any, ClassVar  # noqa: E402

import numba  # noqa: E402
import numpy as np  # noqa: E402
from bench_mavlink import CONTROL_HZ, build, fly  # noqa: E402
from pymavlink.dialects.v20 import common as m2  # noqa: E402

from xrae_jsbsim.analysis.trim import trim  # noqa: E402
from xrae_jsbsim.mavlink.codec import _crc16 as crc16  # noqa: E402
from xrae_jsbsim.plants.registry import derivative_model  # noqa: E402

N_AGENTS = 4
NEIGHBOURS = {1: (2, 3), 2: (1, 4), 3: (1, 4), 4: (2, 3)}  # graph (20)
_CLASSES = (m2.MAVLink_odometry_message, m2.MAVLink_vfr_hud_message,
            m2.MAVLink_set_actuator_control_target_message,
            m2.MAVLink_debug_float_array_message)
_E_OD, _E_HUD, _E_CMD, _E_DFA = (bytes((c.crc_extra,)) for c in _CLASSES)
# header after the magic byte (len, flags, flags, seq, sys, comp, id) + payload values
_S_OD = struct.Struct("<BBBBBBHBQ13f173s")
_S_HUD = struct.Struct("<BBBBBBHBffffhH")
_S_CMD = struct.Struct("<BBBBBBHBQ8fBBB")
_S_DFA = struct.Struct("<BBBBBBHBQH10s7f")
_U_OD, _U_HUD = struct.Struct("<Q13f"), struct.Struct("<ffffhH")
_U_CMD, _U_DFA = struct.Struct("<Q8fBBB"), struct.Struct("<QH10s7f")
_CRC = struct.Struct("<H")
_TAIL = bytes(173)  # covariances, frame ids, reset counter, estimator, quality
_X = [0.01 * i for i in range(12)]


def _odometry(seq: int, sysid: int, t_us: int, x: list[float]) -> bytes:
    cr, sr = math.cos(0.5 * x[9]), math.sin(0.5 * x[9])
    cp, sp = math.cos(0.5 * x[10]), math.sin(0.5 * x[10])
    cy, sy = math.cos(0.5 * x[11]), math.sin(0.5 * x[11])
    body = _S_OD.pack(233, 0, 0, seq, sysid, 1, 331, 0, t_us, x[0], x[1], x[2],
                      cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
                      cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy,
                      x[3], x[4], x[5], x[6], x[7], x[8], _TAIL)
    return b"\xfd" + body + _CRC.pack(crc16(body + _E_OD, 0xFFFF))


def _hud(seq: int, sysid: int) -> bytes:
    body = _S_HUD.pack(20, 0, 0, seq, sysid, 1, 74, 0, 30.0, 29.0, 100.0, 0.1, 90, 60)
    return b"\xfd" + body + _CRC.pack(crc16(body + _E_HUD, 0xFFFF))


def _command(seq: int, sysid: int, t_us: int) -> bytes:
    body = _S_CMD.pack(43, 0, 0, seq, sysid, 191, 139, 0, t_us, 0.1, 0.2, 0.3, 0.4,
                       0.0, 0.0, 0.0, 0.0, 0, sysid, 1)
    return b"\xfd" + body + _CRC.pack(crc16(body + _E_CMD, 0xFFFF))


def _vector(seq: int, sysid: int, t_us: int, x: list[float]) -> bytes:
    body = _S_DFA.pack(48, 0, 0, seq, sysid, 191, 350, 0, t_us, 7, b"XRAE_X", *x[:7])
    return b"\xfd" + body + _CRC.pack(crc16(body + _E_DFA, 0xFFFF))


def _crc_ok(frame: bytes, extra: bytes) -> bool:
    end = 10 + frame[1]
    return crc16(frame[1:end] + extra, 0xFFFF) == frame[end] | frame[end + 1] << 8


def framing_s(n_ticks: int = 20_000) -> float:
    """Wall time [s] per agent-tick of the bare framing work (module docstring, 2)."""
    x = _X
    start = time.perf_counter()
    for k in range(n_ticks):
        seq = k & 0xFF
        od, hud = _odometry(seq, 1, k, x), _hud(seq, 1)
        if not (_crc_ok(od, _E_OD) and _crc_ok(hud, _E_HUD)):
            raise AssertionError("CRC")
        v = _U_OD.unpack_from(od, 10)
        _U_HUD.unpack_from(hud, 10)
        q0, q1, q2, q3 = v[4:8]
        math.atan2(2.0 * (q0 * q1 + q2 * q3), 1.0 - 2.0 * (q1 * q1 + q2 * q2))
        math.asin(2.0 * (q0 * q2 - q3 * q1))
        cmd, dfa = _command(seq, 1, k), _vector(seq, 1, k, x)
        if not (_crc_ok(cmd, _E_CMD) and _crc_ok(dfa, _E_DFA)):
            raise AssertionError("CRC")
        _U_CMD.unpack_from(cmd, 10)
        _U_DFA.unpack_from(dfa, 10)
    return (time.perf_counter() - start) / n_ticks


class _Link:
    __slots__ = ("delivered", "sent", "sink")

    def __init__(self, sink: Callable[[float, bytes], None]) -> None:
        self.sent = self.delivered = 0
        self.sink = sink


class _Node:
    """An endpoint of the lean pipeline: checks a datagram, dispatches, keeps what it needs."""

    _info: ClassVar[dict[int, tuple[bytes, struct.Struct]]] = {
        331: (_E_OD, _U_OD), 74: (_E_HUD, _U_HUD), 139: (_E_CMD, _U_CMD), 350: (_E_DFA, _U_DFA)}
    _last: ClassVar[list[Any]] = [None, None]  # the last datagram checked and its values

    def __init__(self, sysid: int) -> None:
        self.sysid = sysid
        self.frames_ok = 0
        self.odometry: tuple[Any, ...] | None = None
        self.airspeed_mps = 0.0
        self.samples: dict[int, tuple[float, np.ndarray]] = {}
        self.controls = [0.0, 0.0, 0.0, 0.0]
        self.last_stamp_s = -1.0

    def _check(self, data: bytes) -> tuple[int, int, tuple[Any, ...]] | None:
        last = _Node._last
        if data is last[0]:
            return last[1]
        n = len(data)
        if n < 12 or data[0] != 0xFD or data[2] != 0:
            return None
        msg_id = data[7] | data[8] << 8 | data[9] << 16
        info = self._info.get(msg_id)
        end = 10 + data[1]
        if info is None or n != end + 2:
            return None
        extra, unpacker = info
        if crc16(data[1:end] + extra, 0xFFFF) != data[end] | data[end + 1] << 8:
            return None
        out = (msg_id, data[5], unpacker.unpack_from(data, 10))
        last[0], last[1] = data, out
        return out

    def agent_frame(self, _t: float, data: bytes) -> None:
        checked = self._check(data)
        if checked is None:
            return
        msg_id, src, v = checked
        self.frames_ok += 1
        if msg_id == 350:
            if src != self.sysid and v[1] == 7:
                self.samples[src] = (v[0] * 1e-6, np.array(v[3:10]))
        elif msg_id == 331:
            if math.isfinite(sum(v[1:])):
                self.odometry = v
        elif msg_id == 74 and math.isfinite(v[0]) and v[0] >= 0.0:
            self.airspeed_mps = v[0]

    def vehicle_frame(self, t: float, data: bytes) -> None:
        checked = self._check(data)
        if checked is None or checked[0] != 139:
            return
        v = checked[2]
        if v[10] not in (0, self.sysid) or v[11] not in (0, 1) or v[9] != 0:
            return
        roll, pitch, yaw, thr = v[1:5]
        if abs(roll) <= 1.0 and abs(pitch) <= 1.0 and abs(yaw) <= 1.0 and 0.0 <= thr <= 1.0:
            stamp = v[0] * 1e-6
            if t - stamp <= 0.2 and stamp >= self.last_stamp_s:
                self.last_stamp_s = stamp
                self.controls = [-0.349 * pitch, 0.349 * roll, -0.349 * yaw, thr]


def lean_pipeline_s(n_ticks: int = 5_000) -> float:
    """Wall time [s] per agent-tick of the lean pipeline (module docstring, 3)."""
    agents = [_Node(i) for i in range(1, N_AGENTS + 1)]
    vehicles = [_Node(i) for i in range(1, N_AGENTS + 1)]
    up = [_Link(a.agent_frame) for a in agents]
    down = [_Link(v.vehicle_frame) for v in vehicles]
    radio = {i: [_Link(agents[j - 1].agent_frame) for j in NEIGHBOURS[i]] for i in NEIGHBOURS}
    due: list[tuple[_Link, bytes]] = []

    def send(link: _Link, frame: bytes) -> None:
        link.sent += 1
        due.append((link, frame))

    def deliver(t: float) -> None:
        batch = due[:]
        due.clear()
        for link, frame in batch:
            link.delivered += 1
            link.sink(t, frame)

    x = _X
    start = time.perf_counter()
    for k in range(n_ticks):
        t = k / CONTROL_HZ
        t_us = round(t * 1e6)
        seq = k & 0xFF
        for v in vehicles:
            send(up[v.sysid - 1], _odometry(seq, v.sysid, t_us, x))
            send(up[v.sysid - 1], _hud(seq, v.sysid))
        deliver(t)
        for a in agents:
            od = a.odometry
            assert od is not None
            q0, q1, q2, q3 = od[4:8]
            math.atan2(2.0 * (q0 * q1 + q2 * q3), 1.0 - 2.0 * (q1 * q1 + q2 * q2))
            math.asin(2.0 * (q0 * q2 - q3 * q1))
            send(down[a.sysid - 1], _command(seq, a.sysid, t_us))
            vector = _vector(seq, a.sysid, t_us, x)
            for link in radio[a.sysid]:
                send(link, vector)
        deliver(t)
        np.array([v.controls for v in vehicles])
    elapsed = time.perf_counter() - start
    if any(v.last_stamp_s < 0.0 for v in vehicles) or any(len(a.samples) != 2 for a in agents):
        raise AssertionError("the lean pipeline did not carry every frame")
    return elapsed / (n_ticks * N_AGENTS)


@numba.njit(cache=True)
def _odometry_check_compiled(data: np.ndarray, extra: int) -> tuple[bool, float, float, float]:
    end = 10 + data[1]
    crc = 0xFFFF
    for i in range(1, end + 1):
        tmp = (data[i] if i < end else extra) ^ (crc & 0xFF)
        tmp = (tmp ^ (tmp << 4)) & 0xFF
        crc = ((crc >> 8) ^ (tmp << 8) ^ (tmp << 3) ^ (tmp >> 4)) & 0xFFFF
    if crc != (data[end] | (data[end + 1] << 8)):
        return False, 0.0, 0.0, 0.0
    v = data[18:30].copy().view(np.float32)
    return True, float(v[0]), float(v[1]), float(v[2])


def per_frame_us(number: int = 50_000) -> tuple[float, float]:
    """(compiled, Python) cost [us] of one ODOMETRY check (module docstring, 4)."""
    frame = _odometry(0, 1, 123, _X)
    extra = _CLASSES[0].crc_extra

    def compiled() -> tuple[bool, float, float, float]:
        return _odometry_check_compiled(np.frombuffer(frame, dtype=np.uint8), extra)

    def python() -> tuple[Any, ...] | None:
        return _U_OD.unpack_from(frame, 10) if _crc_ok(frame, _E_OD) else None

    ok, *values = compiled()
    head = python()
    if not ok or head is None or values != list(head[1:4]):
        raise AssertionError("the compiled and Python checks disagree")
    return tuple(min(timeit.repeat(f, number=number, repeat=5)) / number * 1e6  # type: ignore[return-value]
                 for f in (compiled, python))


def check_sketch_frames() -> None:
    """The sketch's frames are valid MAVLink 2: stock pymavlink decodes each to its type."""
    mav = m2.MAVLink(None, 9, 9)
    frames = (_odometry(3, 1, 5, _X), _hud(3, 1), _command(3, 1, 5), _vector(3, 1, 5, _X))
    for frame, cls in zip(frames, _CLASSES, strict=True):
        if mav.decode(bytearray(frame)).get_type() != cls.msgname:
            raise AssertionError(f"the sketch's {cls.msgname} frame is not valid")


def main() -> None:
    check_sketch_frames()
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    op = trim(derivative_model("native"), 30.0, 100.0)
    duration_s = 30.0
    agent_ticks = N_AGENTS * round(duration_s * CONTROL_HZ)
    direct = min(fly(build("native", op, "direct", False, False), duration_s)[0]
                 for _ in range(args.repeat)) / agent_ticks
    framing = min(framing_s() for _ in range(args.repeat))
    lean = min(lean_pipeline_s() for _ in range(args.repeat))
    compiled_us, python_us = per_frame_us()
    allowance = 0.3 * direct
    print("per agent-tick, 4-agent paper scenario, native plant, 40 Hz control")
    print(f"  direct run                      {direct * 1e6:6.1f} us  "
          f"(the target allows MAVLink {allowance * 1e6:.1f} us more)")
    print(f"  framing alone                   {framing * 1e6:6.1f} us  "
          f"= {framing / allowance:.2f} of the allowance")
    print(f"  lean pipeline (lower bound)     {lean * 1e6:6.1f} us  "
          f"= {lean / allowance:.2f} of the allowance -> best ratio {1 + lean / direct:.2f}")
    print(f"  one ODOMETRY check: compiled (numba) {compiled_us:.2f} us, "
          f"Python (struct + fastcrc) {python_us:.2f} us")


if __name__ == "__main__":
    main()
