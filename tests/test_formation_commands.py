"""Formation commands from a ground station over UDP: a pymavlink client commands the frame.

A pymavlink MAVLink 2 endpoint on a loopback socket (the OS picks its port) plays
the ground station of a lockstep run on the linear plant: it sends
MAV_CMD_CONDITION_YAW, DO_CHANGE_SPEED, DO_CHANGE_ALTITUDE and PARAM_SET of
XRAE_FORM_SHAPE / XRAE_FORM_SPACE / XRAE_FORM_BANK to every vehicle (target 0) and
reads the COMMAND_ACKs and PARAM_VALUEs; refused values get MAV_RESULT_DENIED or the
unchanged PARAM_VALUE and are counted. Loops are bounded by a tick count.
"""

from __future__ import annotations

import math
import socket
from typing import Any

import pytest
from pymavlink.dialects.v20 import common

from xrae_jsbsim.mavlink import UdpGroundLink
from xrae_jsbsim.sim.frame_setup import scenario_frame
from xrae_jsbsim.sim.loop import LoopConfig, SimulationLoop
from xrae_jsbsim.sim.runner import _build_plant, build_controller, operating_point
from xrae_jsbsim.sim.scenario import scenario_from_dict

pytestmark = pytest.mark.network

TABLE: dict[str, Any] = {
    "name": "gcs_frame", "duration_s": 10.0, "plants": ["linear"],
    "formation": {"graph": "ring:4", "shape": "echelon_right", "spacing_m": 20.0},
}
_M = common


class _Client:
    """A pymavlink ground station on 127.0.0.1 (port from the OS)."""

    def __init__(self) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.setblocking(False)
        self.mav = common.MAVLink(None, srcSystem=255, srcComponent=190)
        self.mav.robust_parsing = True
        self.vehicle_address: tuple[str, int] | None = None
        self.got: list[Any] = []

    @property
    def port(self) -> int:
        return int(self.sock.getsockname()[1])

    def read(self) -> None:
        while True:
            try:
                data, addr = self.sock.recvfrom(65535)
            except BlockingIOError:
                return
            self.vehicle_address = addr
            for msg in self.mav.parse_buffer(data) or []:
                if msg.get_type() in ("COMMAND_ACK", "PARAM_VALUE"):
                    self.got.append(msg)

    def send(self, msg: Any) -> None:
        assert self.vehicle_address is not None
        self.sock.sendto(msg.pack(self.mav), self.vehicle_address)

    def command(self, command: int, *params: float) -> None:
        p = [*params, *([0.0] * (7 - len(params)))]
        self.send(_M.MAVLink_command_long_message(0, 1, command, 0, *p))

    def param_set(self, name: str, value: float) -> None:
        self.send(_M.MAVLink_param_set_message(0, 1, name.encode(), value,
                                               _M.MAV_PARAM_TYPE_REAL32))

    def acks(self, command: int) -> list[int]:
        return [m.result for m in self.got if m.get_type() == "COMMAND_ACK"
                and m.command == command]

    def values(self, name: str) -> list[float]:
        return [m.param_value for m in self.got if m.get_type() == "PARAM_VALUE"
                and m.param_id == name]


def _loop(client: _Client) -> tuple[SimulationLoop, UdpGroundLink]:
    scenario = scenario_from_dict(TABLE)
    op = operating_point(scenario, "linear")
    controller = build_controller(scenario, "linear")
    frame = scenario_frame(scenario, op)
    link = UdpGroundLink(gcs_port=client.port)
    loop = SimulationLoop(_build_plant(scenario, "linear", op, frame), controller.laws,
                          LoopConfig(40.0, gcs_telemetry=True, limits=controller.limits,
                                     references=(op.height_m, op.airspeed_mps)),
                          ground=[link], frame=frame)
    return loop, link


def _run(loop: SimulationLoop, client: _Client, ticks: int) -> None:
    for _ in range(ticks):
        assert loop.step()
        client.read()


def test_a_pymavlink_ground_station_commands_the_formation_and_is_answered() -> None:
    client = _Client()
    loop, link = _loop(client)
    try:
        _run(loop, client, 40)  # HEARTBEATs: the client learns the vehicles' address
        client.command(_M.MAV_CMD_CONDITION_YAW, 90.0, 0.0, 1.0, 0.0)  # right to 090
        client.command(_M.MAV_CMD_DO_CHANGE_SPEED, 0.0, 31.0, -1.0)
        client.command(_M.MAV_CMD_DO_CHANGE_ALTITUDE, 305.0, 0.0)
        client.param_set("XRAE_FORM_SHAPE", 4.0)  # v
        client.param_set("XRAE_FORM_SPACE", 30.0)
        client.param_set("XRAE_FORM_BANK", 25.0)
        t_sent = loop.time_s
        _run(loop, client, 20)
        for cmd in (_M.MAV_CMD_CONDITION_YAW, _M.MAV_CMD_DO_CHANGE_SPEED,
                    _M.MAV_CMD_DO_CHANGE_ALTITUDE):
            assert client.acks(cmd) == [_M.MAV_RESULT_ACCEPTED] * 4  # one per vehicle
        assert client.values("XRAE_FORM_SHAPE") == [4.0] * 4
        assert client.values("XRAE_FORM_SPACE") == [30.0] * 4
        assert client.values("XRAE_FORM_BANK") == [25.0] * 4
        frame = loop.frame
        assert frame is not None
        assert frame.course_target_rad == pytest.approx(math.pi / 2)
        assert (frame.airspeed_target_mps, frame.height_target_m) == (31.0, 305.0)
        assert (frame.shape, frame.spacing_m) == ("v", 30.0)
        assert frame.limits.bank_limit_rad == pytest.approx(math.radians(25.0))
        assert frame.last_command_s >= t_sent
        counters = loop.counters()
        # the run's own ground station sent none: every change came from outside
        assert counters["reference_commands_sent"] == 0
        assert all(v["reference_changes"] == 3 and v["param_changes"] == 3
                   for v in counters["vehicles"].values())
    finally:
        link.close()
        client.sock.close()


def test_refused_formation_commands_get_their_mav_result_and_are_counted() -> None:
    client = _Client()
    loop, link = _loop(client)
    try:
        _run(loop, client, 40)
        client.command(_M.MAV_CMD_CONDITION_YAW, 90.0, 0.0, 2.0, 0.0)  # no direction 2
        client.command(_M.MAV_CMD_CONDITION_YAW, math.nan, 0.0, 0.0, 0.0)
        client.command(_M.MAV_CMD_DO_CHANGE_SPEED, 0.0, 80.0, -1.0)  # beyond 18..45 m/s
        client.param_set("XRAE_FORM_SHAPE", 9.0)  # 7 shapes
        client.param_set("XRAE_FORM_SHAPE", 2.5)  # not an index
        client.param_set("XRAE_FORM_SPACE", -5.0)
        _run(loop, client, 20)
        assert client.acks(_M.MAV_CMD_CONDITION_YAW) == [_M.MAV_RESULT_DENIED] * 8
        assert client.acks(_M.MAV_CMD_DO_CHANGE_SPEED) == [_M.MAV_RESULT_DENIED] * 4
        # refused writes answer with the unchanged value (index 3: echelon_right)
        assert client.values("XRAE_FORM_SHAPE") == [3.0] * 8
        assert client.values("XRAE_FORM_SPACE") == [20.0] * 4
        for v in loop.counters()["vehicles"].values():
            assert (v["command_long_denied"], v["param_set_refused"]) == (3, 3)
            assert v["reference_changes"] == 0 and v["param_changes"] == 0
        frame = loop.frame
        assert frame is not None and frame.shape == "echelon_right"
        assert frame.last_command_s == 0.0  # nothing reached the frame
    finally:
        link.close()
        client.sock.close()


def test_condition_yaw_without_a_formation_frame_is_unsupported() -> None:
    from xrae_jsbsim.mavlink.protocol import ChannelMap
    from xrae_jsbsim.mavlink.vehicle import Vehicle, VehicleSettings
    from xrae_jsbsim.sim.laws import aircraft_law_limits

    v = Vehicle(1, [0.0, 0.0, 0.0, 0.5], ChannelMap.from_limits(aircraft_law_limits()),
                VehicleSettings(control_hz=40.0), 300.0, 30.0)
    assert v.condition_yaw(90.0, 0.0, 0.0, 0.0) == _M.MAV_RESULT_UNSUPPORTED
    assert "XRAE_FORM_SHAPE" not in [p.name for p in v.params.params]  # the paper's table
