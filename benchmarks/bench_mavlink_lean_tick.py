"""Experiment: a flattened MAVLink control tick on the real objects, against the real one.

benchmarks/bench_mavlink_floor.py bounds the MAVLink path's cost from below
with a sketch. This experiment asks how much of the gap is layering (calls
through Network, Endpoint, FrameDecoder and the handlers) rather than
required work. It replaces :meth:`SimulationLoop._mavlink_tick` of a real
loop by :func:`lean_tick`, which does the same work on the same objects in
flat code:

- each vehicle's ODOMETRY and VFR_HUD packed by one struct each (header and
  payload together);
- the frames of ideal links counted on their links and, after a length,
  flags and CRC check and an unpack, handed to the receiver's real handlers
  (``_on_odometry``, ``_on_airspeed``, ``_on_actuators``, ``_keep_sample``)
  with its parse counters kept as the real decoder keeps them;
- each agent's step the real :meth:`AgentController.step`;
- commands and neighbour vectors delivered only after every agent stepped,
  as in the real tick;
- ground-station frames and the failsafe through the real network and methods.

It covers only the fault-free, unsigned case (it refuses a network with faults). Every run
checks that the heights are bit-identical to the real MAVLink run and that
every counter of every vehicle, agent and link is equal. It is a measurement,
not part of the testbed.

Run: ``python benchmarks/bench_mavlink_lean_tick.py [--repeat 7]``.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # as in bench_mavlink.py

import argparse  # noqa: E402
import math  # noqa: E402
import statistics  # noqa: E402
import struct  # noqa: E402
import types  # noqa: E402

import numpy as np  # noqa: E402
from bench_mavlink import build, fly  # noqa: E402
from bench_mavlink_floor import (  # noqa: E402
    _CLASSES,
    _CRC,
    _E_CMD,
    _E_DFA,
    _E_HUD,
    _E_OD,
    _S_HUD,
    _U_CMD,
    _U_HUD,
    _U_OD,
)

from xrae_jsbsim import states as st  # noqa: E402
from xrae_jsbsim.analysis.trim import trim  # noqa: E402
from xrae_jsbsim.frames import euler_to_quaternion  # noqa: E402
from xrae_jsbsim.mavlink import agent as agent_module  # noqa: E402
from xrae_jsbsim.mavlink import vehicle as vehicle_module  # noqa: E402
from xrae_jsbsim.mavlink.codec import _crc16 as crc16  # noqa: E402
from xrae_jsbsim.operating_point import OperatingPoint  # noqa: E402
from xrae_jsbsim.plants.registry import derivative_model  # noqa: E402
from xrae_jsbsim.sim.loop import SimulationLoop  # noqa: E402

_OD_ID, _HUD_ID, _CMD_ID, _DFA_ID = (c.id for c in _CLASSES)
_TAIL = vehicle_module._ODOMETRY_TAIL
_OD_LEN = _U_OD.size + len(_TAIL)
# header after the magic byte (len, flags, flags, seq, sys, comp, id lo, id hi) + head values
_S_OD = struct.Struct("<BBBBBBHB" + _U_OD.format.lstrip("<"))
_U_DFA = _CLASSES[3].unpacker  # all 58 data values (the floor's sketch sends 7)


def _finish(body: bytes, crc_extra: bytes) -> bytes:
    """Truncate trailing zeros (MAVLink 2) and close the frame with its CRC."""
    if body[-1] == 0:
        payload = body[9:].rstrip(b"\x00") or body[9:10]
        body = bytes((len(payload),)) + body[1:9] + payload
    return b"\xfd" + body + _CRC.pack(crc16(body + crc_extra, 0xFFFF))


def _crc_ok(frame: bytes, crc_extra: bytes) -> bool:
    end = 10 + frame[1]
    return (len(frame) == end + 2 and frame[2] == 0
            and crc16(frame[1:end] + crc_extra, 0xFFFF) == frame[end] | frame[end + 1] << 8)


def lean_tick(
    self: SimulationLoop, t: float, states: np.ndarray, airspeeds: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """:meth:`SimulationLoop._mavlink_tick` on ideal links without signing, flattened."""
    rows, air = states.tolist(), airspeeds.tolist()
    t_us = round(t * 1e6)
    vehicles, agents, net = self.vehicles, self.agents, self.network
    for k in range(self.n):  # 1. telemetry to the agents
        v, a, x = vehicles[k], agents[k], rows[k]
        q0, q1, q2, q3 = euler_to_quaternion(x[st.PHI], x[st.THETA], x[st.PSI])
        vn, ve, vd = vehicle_module._body_to_ned(x)
        mav = v.endpoint.mav
        seq = mav.seq
        mav.seq = (seq + 2) & 0xFF
        od = _finish(_S_OD.pack(_OD_LEN, 0, 0, seq, v.sysid, 1, _OD_ID, 0, t_us, x[st.NORTH],
                                x[st.EAST], -x[st.HEIGHT], q0, q1, q2, q3, x[st.U], x[st.V],
                                x[st.W], x[st.P], x[st.Q], x[st.R]) + _TAIL, _E_OD)
        thr = float(v.applied_controls()[st.THROTTLE])
        hud = _finish(_S_HUD.pack(20, 0, 0, (seq + 1) & 0xFF, v.sysid, 1, _HUD_ID, 0, air[k],
                                  math.hypot(vn, ve), x[st.HEIGHT], -vd,
                                  int(math.degrees(x[st.PSI]) % 360.0),
                                  max(0, min(100, round(100.0 * thr)))), _E_HUD)
        v.stats.frames_sent += 2
        (link,) = self._onboard_out[k]
        link.stats.sent += 2
        link.stats.delivered += 2
        ps = a.endpoint.parse_stats
        if _crc_ok(od, _E_OD):
            ps.bytes_in += len(od)
            ps.frames_ok += 1
            a._on_odometry(_U_OD.unpack_from(od, 10))
        if _crc_ok(hud, _E_HUD):
            ps.bytes_in += len(hud)
            ps.frames_ok += 1
            a._on_airspeed(_U_HUD.unpack(hud[10:10 + hud[1]] + bytes(_U_HUD.size - hud[1]))[0])
    for side in self._ground:  # ground-station frames: the real network
        for frame in side.poll(t):
            net.send_on(self._ground_out, frame, t)
    net.deliver_due(t)
    outs = []
    for k in range(self.n):  # 2. every agent steps ...
        out = agents[k].step()
        outs.append(out)
        if out is not None:
            self._agent_onboard[k][0].stats.sent += 1
            for link in self._agent_radio[k]:
                link.stats.sent += 1
    for k in range(self.n):  # ... then commands and vectors are delivered
        out = outs[k]
        if out is None:
            continue
        cmd, dfa = out
        v = vehicles[k]
        self._agent_onboard[k][0].stats.delivered += 1
        ps = v.endpoint.parse_stats
        if _crc_ok(cmd, _E_CMD):
            ps.bytes_in += len(cmd)
            ps.frames_ok += 1
            c = _U_CMD.unpack_from(cmd, 10)
            v._on_actuators(t, c[10], c[11], c[9], c[1:5], c[0])
        if not _crc_ok(dfa, _E_DFA):
            continue
        values = _U_DFA.unpack(dfa[10:10 + dfa[1]] + bytes(_U_DFA.size - dfa[1]))
        src = dfa[5]
        for link in self._agent_radio[k]:
            link.stats.delivered += 1
            receiver = agents[link.dst.index - 1]
            rps = receiver.endpoint.parse_stats
            rps.bytes_in += len(dfa)
            rps.frames_ok += 1
            if (src not in receiver._neighbours
                    or values[agent_module._DFA_ARRAY_ID] != receiver._n
                    or not values[agent_module._DFA_NAME].startswith(agent_module._NAME_FIELD)):
                receiver.stats.bad_vectors += 1
                continue
            receiver._keep_sample(src, agent_module._shared_sample(values, receiver._n))
    net.deliver_due(t)
    for k, v in enumerate(vehicles):  # 3. failsafe, as in the real tick
        for frame in v.check_failsafe(t):
            net.send_on(self._gcs_out[k], frame, t)
    net.deliver_due(t)
    return self._vehicle_controls(), np.array([v.watchdog.active for v in vehicles])


def lean_loop(op: OperatingPoint) -> SimulationLoop:
    """The benchmark's MAVLink loop with :func:`lean_tick` in place of its tick."""
    loop = build("native", op, "mavlink", False, False)
    if any(link.outages or link.loss_probability or link.latency_s or link.jitter_s
           for link in loop.network.links()):
        raise ValueError("lean_tick covers ideal links only")
    loop._mavlink_tick = types.MethodType(lean_tick, loop)  # type: ignore[method-assign]
    return loop


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeat", type=int, default=7)
    args = parser.parse_args()
    op = trim(derivative_model("native"), 30.0, 100.0)
    real, lean = build("native", op, "mavlink", False, False), lean_loop(op)
    fly(real, 30.0)
    fly(lean, 30.0)
    dh = float(np.abs(real.records().height_m - lean.records().height_m).max())
    if dh != 0.0 or real.counters() != lean.counters():
        raise AssertionError(f"the lean tick differs from the real one (max |dh| {dh} m)")
    best = {"direct": math.inf, "mavlink": math.inf, "lean": math.inf}
    ratios: dict[str, list[float]] = {"mavlink": [], "lean": []}
    for _ in range(args.repeat):  # side by side, interleaved
        wall = {
            "direct": fly(build("native", op, "direct", False, False), 30.0)[0],
            "mavlink": fly(build("native", op, "mavlink", False, False), 30.0)[0],
            "lean": fly(lean_loop(op), 30.0)[0],
        }
        for name, w in wall.items():
            best[name] = min(best[name], w)
        for name in ratios:
            ratios[name].append(wall[name] / wall["direct"])
    print("4-agent paper scenario, native plant, 30 s; lean tick: bit-identical heights, "
          "equal counters")
    for name, w in best.items():
        line = f"  {name:8s} best {w:6.3f} s wall   best ratio to direct {w / best['direct']:.2f}"
        if name in ratios:
            line += f"   median side-by-side ratio {statistics.median(ratios[name]):.2f}"
        print(line)


if __name__ == "__main__":
    main()
