"""flight.acmi: a run as a Tacview ACMI 2.2 text recording, the format flight-test people open.

The file (UTF-8 with a byte-order mark, LF line ends) holds:

- the header ``FileType=text/acmi/tacview``, ``FileVersion=2.2`` and the global object's
  ``ReferenceTime`` (:data:`REFERENCE_TIME`, fixed, so that a run's file is the same byte
  for byte every time), ``ReferenceLongitude`` and ``ReferenceLatitude`` (the NED origin),
  ``DataSource``, ``DataRecorder``, ``Title`` and ``Comments`` (the conversion below);
- one object per aircraft (id ``10000000 + agent``, hexadecimal): ``Name`` (the aircraft),
  ``Type=Air+FixedWing``, ``Group`` (the formation: the scenario's label), ``Slot`` (its
  place in the formation, 0 for agent 1), ``Color``, ``CallSign`` (``agent I``), and at
  every written sample ``T = longitude | latitude | altitude | roll | pitch | yaw`` with
  ``TAS`` [m/s], ``AOA`` and ``AOS`` [deg] (the air angles of :mod:`.tracks`);
- with a formation frame, the frame's reference point (id :data:`FRAME_OBJECT_ID`) and each
  aircraft's slot (id ``20000000 + agent``) as ``Navaid+Waypoint`` objects of the group,
  their yaw the frame's course;
- a bookmark ``0,Event=Bookmark|ids|text`` at each event of the run (:func:`.tracks.run_events`:
  impulses, gusts, reference steps, formation commands, link cuts and restores, a
  divergence) and at each lost link the record shows (:func:`.tracks.record_events`: a
  vehicle in and out of failsafe, a law starting and stopping to drop neighbour vectors),
  at its own time.

Positions: a flat Earth around the NED origin, the MAVLink vehicles' own
(:class:`xrae_jsbsim.mavlink.messages.Geodesy`, GLOBAL_POSITION_INT): latitude offset
``degrees(north / R)``, longitude offset ``degrees(east / (R cos(lat0)))`` with
R = :data:`EARTH_RADIUS_M`; the file holds the offsets (the reader adds the reference
point, as the format says), :data:`DEGREE_DECIMALS` decimals (1.1e-5 m north, 1.6e-5 m
east at 47.4 deg), so :meth:`FlatEarth.north_east_m` gives the run's positions back within
2e-5 m. Altitude is the height above mean sea level [m], 4 decimals. Angles in degrees:
roll positive right wing down, pitch nose up, yaw clockwise from true north, as the
format and the plant's Euler angles both have them.

Samples are written at most :data:`MAX_RATE_HZ` per second (every k-th recorded tick,
the first and the last always), a few hundred kilobytes per aircraft and minute.

Text (names, the group, bookmarks) is escaped as the format says: a comma as ``\\,``, an
end of line as ``\\`` followed by the line end; a backslash, which the format does not
escape, is written as ``/``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from xrae_jsbsim.sim.record import FRAME_COURSE
from xrae_jsbsim.sim.tracks import RunEvent, Tracks, record_events, run_events, tracks_of

if TYPE_CHECKING:
    from xrae_jsbsim.sim.evaluation.result import RunOutput

__all__ = [
    "ACMI_FILE",
    "AIRCRAFT_ID_BASE",
    "COLORS",
    "DEGREE_DECIMALS",
    "EARTH_RADIUS_M",
    "FRAME_COLOR",
    "FRAME_OBJECT_ID",
    "MAX_RATE_HZ",
    "ORIGIN_LAT_DEG",
    "ORIGIN_LON_DEG",
    "REFERENCE_TIME",
    "SLOT_ID_BASE",
    "AcmiObjects",
    "FlatEarth",
    "acmi_name",
    "acmi_text",
    "escape_text",
    "run_acmi",
    "written_samples",
]

#: The recording of a single run; several runs in one folder write ``flight_<key>.acmi``.
ACMI_FILE = "flight.acmi"
#: ReferenceTime of every file: the runs' simulated clock starts there (fixed, so that a
#: run's file is reproducible byte for byte).
REFERENCE_TIME = "2000-01-01T00:00:00Z"
#: Radius of the flat Earth [m]: WGS-84's equatorial radius, as the vehicles' Geodesy.
EARTH_RADIUS_M = 6_378_137.0
#: The NED origin [deg]: the vehicles' default (``mavlink.vehicle.VehicleSettings``).
ORIGIN_LAT_DEG = 47.397742
ORIGIN_LON_DEG = 8.545594
#: Decimals of the latitude and longitude offsets [deg]: 1e-10 deg is 1.1e-5 m.
DEGREE_DECIMALS = 10
#: Most samples per second written per object [Hz].
MAX_RATE_HZ = 20.0
#: Object ids (hexadecimal in the file): aircraft ``AIRCRAFT_ID_BASE + agent``, slots
#: ``SLOT_ID_BASE + agent``, the formation frame's reference point ``FRAME_OBJECT_ID``.
AIRCRAFT_ID_BASE = 0x10000000
SLOT_ID_BASE = 0x20000000
FRAME_OBJECT_ID = 0x30000000
#: Tacview's colours, one per aircraft (and its slot) in turn; the frame's is FRAME_COLOR.
COLORS: tuple[str, ...] = ("Blue", "Red", "Green", "Orange", "Violet", "Cyan")
FRAME_COLOR = "Yellow"


@dataclass(frozen=True)
class FlatEarth:
    """The flat Earth around a reference point: NED offsets [m] <-> degree offsets.

    Linear both ways, so :meth:`north_east_m` inverts :meth:`offsets_deg` exactly (up to
    the floating point's 1e-16 relative).

    >>> fe = FlatEarth(ORIGIN_LAT_DEG, ORIGIN_LON_DEG)
    >>> dlat, dlon = fe.offsets_deg(np.array([1000.0]), np.array([-250.0]))
    >>> [round(float(v[0]), 9) for v in fe.north_east_m(dlat, dlon)]
    [1000.0, -250.0]
    """

    lat0_deg: float
    lon0_deg: float
    radius_m: float = EARTH_RADIUS_M

    @property
    def _east_radius_m(self) -> float:
        return self.radius_m * math.cos(math.radians(self.lat0_deg))

    def offsets_deg(self, north_m: np.ndarray, east_m: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray]:
        """Latitude and longitude offsets from the reference point [deg]."""
        return (np.degrees(np.asarray(north_m, float) / self.radius_m),
                np.degrees(np.asarray(east_m, float) / self._east_radius_m))

    def north_east_m(self, dlat_deg: np.ndarray, dlon_deg: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray]:
        """North and east [m] of latitude and longitude offsets [deg]."""
        return (np.radians(np.asarray(dlat_deg, float)) * self.radius_m,
                np.radians(np.asarray(dlon_deg, float)) * self._east_radius_m)


def escape_text(text: str) -> str:
    r"""A text property's value as ACMI writes it.

    >>> escape_text("V, of four\nleft")
    'V\\, of four\\\nleft'
    """
    text = text.replace("\\", "/").replace("\r\n", "\n").replace("\r", "\n")
    return text.replace(",", "\\,").replace("\n", "\\\n")


def written_samples(time_s: np.ndarray, max_rate_hz: float = MAX_RATE_HZ) -> np.ndarray:
    """Indices of the samples written: every k-th, k the smallest that keeps the rate at
    most ``max_rate_hz``, the last sample always.

    >>> written_samples(np.arange(0.0, 1.01, 0.02)).tolist()[:3]
    [0, 3, 6]
    """
    n = time_s.size
    if n < 2:
        return np.arange(n)
    dt = float(time_s[-1] - time_s[0]) / (n - 1)
    step = max(1, math.ceil(1.0 / (max_rate_hz * dt) - 1e-9)) if dt > 0 else 1
    idx = np.arange(0, n, step)
    return idx if idx[-1] == n - 1 else np.append(idx, n - 1)


@dataclass(frozen=True)
class AcmiObjects:
    """What names the objects of one file.

    Attributes
    ----------
    group
        The formation's name (``Group`` of every object).
    agent_ids
        The aircraft, in slot order.
    aircraft_name
        ``Name`` of the aircraft objects.
    title, source
        ``Title`` and ``DataSource`` of the recording.
    """

    group: str
    agent_ids: tuple[int, ...]
    aircraft_name: str = "X-RAE1"
    title: str = ""
    source: str = "xrae-jsbsim"


def _header(objects: AcmiObjects, earth: FlatEarth) -> list[str]:
    note = (f"positions on a flat Earth around the reference point: latitude offset "
            f"degrees(north / {earth.radius_m:.1f} m), longitude offset degrees(east / "
            f"({earth.radius_m:.1f} m cos(reference latitude))); altitude above mean sea level")
    return ["\ufeffFileType=text/acmi/tacview", "FileVersion=2.2",
            f"0,ReferenceTime={REFERENCE_TIME}",
            f"0,ReferenceLongitude={earth.lon0_deg!r}", f"0,ReferenceLatitude={earth.lat0_deg!r}",
            f"0,DataSource={escape_text(objects.source)}", "0,DataRecorder=xrae-jsbsim",
            f"0,Title={escape_text(objects.title or objects.group)}",
            f"0,Comments={escape_text(note)}"]


def _first_properties(objects: AcmiObjects, k: int) -> str:
    agent = objects.agent_ids[k]
    return (f",Name={escape_text(objects.aircraft_name)},Type=Air+FixedWing,"
            f"Group={escape_text(objects.group)},Slot={k},Color={COLORS[k % len(COLORS)]},"
            f"CallSign=agent {agent}")


def _marker_properties(objects: AcmiObjects, name: str, k: int | None) -> str:
    color = FRAME_COLOR if k is None else COLORS[k % len(COLORS)]
    return (f",Name={escape_text(name)},Type=Navaid+Waypoint,"
            f"Group={escape_text(objects.group)},Color={color}")


def _bookmark(event: RunEvent, objects: AcmiObjects) -> str:
    ids = "".join(f"{AIRCRAFT_ID_BASE + a:x}|" for a in event.agents if a in objects.agent_ids)
    return f"0,Event=Bookmark|{ids}{escape_text(event.text.replace('|', '/'))}"


@dataclass(frozen=True)
class _Object:
    """One object's lines: its id, its properties (written once, on its first line) and
    the rest of each written sample's line (None where a value is not finite)."""

    oid: int
    properties: str
    bodies: list[str | None]


def _bodies(dlat: np.ndarray, dlon: np.ndarray, alt: np.ndarray, angles_deg: np.ndarray,
            extra: np.ndarray | None = None) -> list[str | None]:
    """``T=...`` (and ``TAS``, ``AOA``, ``AOS`` when ``extra`` (S, 3) is given) per sample."""
    d = DEGREE_DECIMALS
    cols = np.column_stack([dlon, dlat, alt, angles_deg] + ([] if extra is None else [extra]))
    finite = np.isfinite(cols).all(axis=1).tolist()
    rows = cols.tolist()
    if extra is None:
        return [f"T={r[0]:.{d}f}|{r[1]:.{d}f}|{r[2]:.4f}|{r[3]:.4f}|{r[4]:.4f}|{r[5]:.4f}"
                if ok else None for r, ok in zip(rows, finite, strict=True)]
    return [f"T={r[0]:.{d}f}|{r[1]:.{d}f}|{r[2]:.4f}|{r[3]:.4f}|{r[4]:.4f}|{r[5]:.4f},"
            f"TAS={r[6]:.3f},AOA={r[7]:.3f},AOS={r[8]:.3f}" if ok else None
            for r, ok in zip(rows, finite, strict=True)]


def _objects(tracks: Tracks, objects: AcmiObjects, earth: FlatEarth,
             idx: np.ndarray) -> list[_Object]:
    """Every object of the file, its lines at the samples ``idx``."""
    out = []
    for k, agent in enumerate(objects.agent_ids):
        dlat, dlon = earth.offsets_deg(tracks.north_m[k, idx], tracks.east_m[k, idx])
        att = np.degrees(np.column_stack([tracks.roll_rad[k, idx], tracks.pitch_rad[k, idx],
                                          tracks.yaw_rad[k, idx]]))
        extra = np.column_stack([tracks.airspeed_mps[k, idx],
                                 np.degrees(tracks.alpha_rad[k, idx]),
                                 np.degrees(tracks.sideslip_rad[k, idx])])
        out.append(_Object(AIRCRAFT_ID_BASE + agent, _first_properties(objects, k),
                           _bodies(dlat, dlon, tracks.height_m[k, idx], att, extra)))
    if tracks.slot_m is None or tracks.frame is None:
        return out
    heading = np.column_stack([np.zeros((idx.size, 2)),
                               np.degrees(tracks.frame[idx, FRAME_COURSE])])
    for k, agent in enumerate(objects.agent_ids):
        slot = tracks.slot_m[k, idx]
        dlat, dlon = earth.offsets_deg(slot[:, 0], slot[:, 1])
        out.append(_Object(SLOT_ID_BASE + agent,
                           _marker_properties(objects, f"slot of agent {agent}", k),
                           _bodies(dlat, dlon, slot[:, 2], heading)))
    fr = tracks.frame[idx]
    dlat, dlon = earth.offsets_deg(fr[:, 0], fr[:, 1])
    out.append(_Object(FRAME_OBJECT_ID, _marker_properties(objects, "formation reference", None),
                       _bodies(dlat, dlon, fr[:, 2], heading)))
    return out


def acmi_text(tracks: Tracks, objects: AcmiObjects, events: Sequence[RunEvent] = (),
              earth: FlatEarth | None = None, max_rate_hz: float = MAX_RATE_HZ) -> str:
    """The ACMI 2.2 text of ``tracks`` (their rows in ``objects.agent_ids`` order), with a
    bookmark at each of ``events``; ``earth`` defaults to the vehicles' NED origin. A
    sample with a value that is not finite is left out of its object's lines."""
    earth = earth or FlatEarth(ORIGIN_LAT_DEG, ORIGIN_LON_DEG)
    lines = _header(objects, earth)
    pending = sorted(events, key=lambda e: e.time_s)
    idx = written_samples(tracks.time_s, max_rate_hz)
    items = _objects(tracks, objects, earth, idx)
    named = [False] * len(items)
    e = 0
    for n, t in enumerate(tracks.time_s[idx].tolist()):
        while e < len(pending) and pending[e].time_s < t:
            lines += [f"#{pending[e].time_s!r}", _bookmark(pending[e], objects)]
            e += 1
        lines.append(f"#{t!r}")
        while e < len(pending) and pending[e].time_s == t:
            lines.append(_bookmark(pending[e], objects))
            e += 1
        for m, item in enumerate(items):
            body = item.bodies[n]
            if body is None:
                continue
            lines.append(f"{item.oid:x},{body}" + ("" if named[m] else item.properties))
            named[m] = True
    for event in pending[e:]:
        lines += [f"#{event.time_s!r}", _bookmark(event, objects)]
    return "\n".join(lines) + "\n"


def acmi_name(key: str, n_runs: int) -> str:
    """flight.acmi for a single run, ``flight_<key>.acmi`` for several (as timeseries)."""
    return ACMI_FILE if n_runs == 1 else f"flight_{key}.acmi"


def run_acmi(result: RunOutput) -> str:
    """The ACMI text of one run: its tracks, objects named after its scenario, its events."""
    s = result.scenario
    objects = AcmiObjects(group=s.label, agent_ids=tuple(result.agent_ids),
                          title=f"{s.label} on the {result.plant} plant",
                          source=f"xrae-jsbsim, {result.plant} plant, {result.transport}")
    record = result.record
    duration = float(record.time_s[-1]) if record.time_s.size else 0.0
    events = run_events(s, duration, result.divergence) + record_events(
        record, result.agent_ids)
    return acmi_text(tracks_of(record), objects, sorted(events, key=lambda e: e.time_s))
