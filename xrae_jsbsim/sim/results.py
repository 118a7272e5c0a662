"""Write a run's results: timeseries.csv, flight.acmi, summary.json, run.log, telemetry.tlog,
manifest.json, as one whole folder.

Every file is first written into a hidden sibling of the output folder;
:meth:`ResultWriter.commit` writes ``manifest.json`` (the list of every file
and the SHA-256 of each other one) and replaces the previous folder in one
rename (:mod:`xrae_jsbsim.sim.result_folder`). A reader sees the old run or
the new one, never a mix; a run that fails or is killed before the rename
leaves the old folder as it was; the folder holds exactly the files its
manifest lists.

timeseries.csv has one row per sample and one column per agent and quantity,
with the unit in the header: ``time_s, a1.height_m, a1.airspeed_mps,
a1.u_mps, a1.w_mps, a1.q_rps, a1.theta_rad, a1.elevator_rad, a1.aileron_rad,
a1.rudder_rad, a1.throttle_frac, a1.height_ref_m, a1.airspeed_ref_mps,
a1.failsafe_flag, a1.neighbours_used, a1.neighbours_dropped, a2...``: the run's
:class:`~xrae_jsbsim.sim.record.RunRecord`, column by column (references as
the laws held them; failsafe 0/1; neighbour vectors used and dropped at the tick,
``nan`` where the controller does not report them: a plug-in). After those, so that no
older column moves, the tracks (:mod:`xrae_jsbsim.sim.tracks`): per agent
``aI.north_m, aI.east_m, aI.roll_rad, aI.yaw_rad, aI.alpha_rad, aI.sideslip_rad``, and
with a formation frame ``aI.slot_north_m, aI.slot_east_m, aI.slot_height_m,
aI.slot_along_error_m, aI.slot_cross_error_m, aI.slot_height_error_m``, then the frame's
columns once (``frame_north_m ... frame_airspeed_mps``).

flight.acmi is the run as a Tacview ACMI 2.2 recording (:mod:`xrae_jsbsim.sim.acmi`).

telemetry.tlog (when the run recorded it) holds every MAVLink frame of the
run in the ``.tlog`` layout (:mod:`xrae_jsbsim.mavlink.tlog`), listed in the
manifest with its SHA-256 like every other file.

run.log holds the log records of the command while the writer was open, then
for each run its own records and its fault table: for each kind of fault and
source the count, the first and the last occurrence with its time and its
traceback (:mod:`xrae_jsbsim.sim.runlog`).
"""

from __future__ import annotations

import errno
import hashlib
import importlib.metadata
import json
import logging
import math
import os
import platform
import shutil
import sys
from collections.abc import Callable, Sequence
from datetime import UTC, datetime
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any

import numpy as np

from xrae_jsbsim.sim import result_folder as folder
from xrae_jsbsim.sim.acmi import acmi_name, run_acmi
from xrae_jsbsim.sim.result_folder import MANIFEST, ResultsError
from xrae_jsbsim.sim.runlog import RecordCapture, RunLog, run_log_text
from xrae_jsbsim.sim.tracks import track_columns, track_table, tracks_of

if TYPE_CHECKING:
    from xrae_jsbsim.sim.evaluation.result import RunResult
    from xrae_jsbsim.sim.evaluation.summary_types import RunEntry

__all__ = [
    "PACKAGES",
    "RUN_LOG",
    "TIMESERIES_QUANTITIES",
    "TLOG",
    "WRITE_FAILURES",
    "ResultWriter",
    "ResultsError",
    "add_runs",
    "has_frame",
    "manifest",
    "run_key",
    "sha256_file",
    "timeseries_columns",
    "timeseries_table",
    "tlog_name",
    "write_json",
]

#: Per-agent columns of timeseries.csv: (header suffix, :class:`RunRecord` attribute or
#: control index); failsafe is 0/1, the neighbour counts are vectors per tick.
TIMESERIES_QUANTITIES: tuple[tuple[str, str | int], ...] = (
    ("height_m", "height_m"),
    ("airspeed_mps", "airspeed_mps"),
    ("u_mps", "u_mps"),
    ("w_mps", "w_mps"),
    ("q_rps", "q_rps"),
    ("theta_rad", "theta_rad"),
    ("elevator_rad", 0),
    ("aileron_rad", 1),
    ("rudder_rad", 2),
    ("throttle_frac", 3),
    ("height_ref_m", "height_ref_m"),
    ("airspeed_ref_mps", "airspeed_ref_mps"),
    ("failsafe_flag", "failsafe"),
    ("neighbours_used", "neighbours_used"),
    ("neighbours_dropped", "neighbours_dropped"),
    ("wind_north_mps", "wind_north_mps"),
    ("wind_east_mps", "wind_east_mps"),
    ("wind_down_mps", "wind_down_mps"),
)
#: The log file of every results folder.
RUN_LOG = "run.log"
#: The telemetry log of a single run: every MAVLink frame (:mod:`xrae_jsbsim.mavlink.tlog`).
TLOG = "telemetry.tlog"
#: errno values of a write the file system refused for want of room: a full disk, the
#: process's file size limit (``ulimit -f``, SIGXFSZ ignored as Python does), a quota.
WRITE_FAILURES: frozenset[int] = frozenset(
    {errno.ENOSPC, errno.EFBIG, getattr(errno, "EDQUOT", errno.ENOSPC)})
#: Distributions whose versions go into the manifest.
PACKAGES: tuple[str, ...] = (
    "xrae-jsbsim", "numpy", "scipy", "control", "networkx", "numba", "pymavlink",
    "jsbsim", "matplotlib",
)


def timeseries_columns(agent_ids: Sequence[int], with_frame: bool = False) -> list[str]:
    """Header of timeseries.csv for these agents: ``time_s``, each agent's
    :data:`TIMESERIES_QUANTITIES`, then the track columns (:func:`~.tracks.track_columns`:
    positions, roll, yaw, air angles; with a formation frame the slots, slot errors and
    the frame's columns), after the older ones so that no older column moves."""
    return (["time_s"] + [f"a{a}.{q}" for a in agent_ids for q, _ in TIMESERIES_QUANTITIES]
            + track_columns(list(agent_ids), with_frame))


def timeseries_table(result: RunResult) -> np.ndarray:
    """The (T, 1 + 18 N + track columns) table of a run, read from its record as the loop
    left it, in :func:`timeseries_columns` order."""
    rec = result.record
    cols = [rec.time_s]
    for k in range(rec.n_agents):
        for _, src in TIMESERIES_QUANTITIES:
            col = (rec.controls[k, :, src] if isinstance(src, int)
                   else getattr(rec, src)[k])
            if src in _COUNTS:  # the loop's -1: not reported, not a count
                col = np.where(col < 0, np.nan, col)
            cols.append(col)
    return np.column_stack([*cols, track_table(tracks_of(rec))])


def has_frame(result: RunResult) -> bool:
    """Whether the run flew a formation in a moving frame (its CSV has the slot columns)."""
    return result.record.slot_m is not None and result.record.frame is not None


#: Record series of timeseries.csv that are counts (the loop marks "not reported" -1).
_COUNTS = frozenset({"neighbours_used", "neighbours_dropped"})


def _clean(obj: Any) -> Any:
    """JSON-safe copy: numpy scalars to Python, non-finite floats to None."""
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _clean(obj.tolist())
    if isinstance(obj, np.generic):
        return _clean(obj.item())
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def write_json(path: Path, data: Any) -> None:
    """Write ``data`` as indented JSON (non-finite numbers as null)."""
    path.write_text(json.dumps(_clean(data), indent=2, allow_nan=False) + "\n")


def sha256_file(path: Path) -> str:
    """Hex SHA-256 of a file's bytes."""
    h = hashlib.sha256()
    with Path(path).open("rb") as f:
        for block in iter(lambda: f.read(1 << 16), b""):
            h.update(block)
    return h.hexdigest()


def _versions() -> dict[str, str | None]:
    out: dict[str, str | None] = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = None
    return out


def manifest(
    scenario_files: Sequence[Path],
    seeds: dict[str, int],
    command_line: Sequence[str] | None = None,
    extra: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """The manifest: scenario files and their SHA-256, package versions, seeds, command line."""
    files = []
    for p in scenario_files:
        p = Path(p)
        files.append({"path": str(p), "sha256": sha256_file(p) if p.is_file() else None})
    return {
        "created_utc": datetime.now(UTC).isoformat(timespec="seconds"),
        "command_line": list(sys.argv if command_line is None else command_line),
        "scenario_files": files,
        "seeds": seeds,
        "versions": _versions(),
        "platform": platform.platform(),
        **(extra or {}),
    }


class ResultWriter:
    """Collect a run's files in a hidden folder; make it ``out_dir`` on commit, whole.

    Use as a context manager: leaving the block without :meth:`commit`
    (an exception) discards everything and leaves ``out_dir`` as it was.
    ``manifest.json`` is written by :meth:`commit`, from what :meth:`json`
    was given for it plus ``files`` (every file of the folder) and
    ``sha256`` (of each other file). :meth:`commit` also writes ``run.log``:
    the records logged while the writer was open (on any logger, as far as
    their levels let them through), then the :class:`~.runlog.RunLog` of
    each run given to :meth:`add_logs`.

    Raises
    ------
    ResultsError
        ``out_dir`` cannot be written, or holds files that are not a run's
        (it is never deleted then).

    Examples
    --------
    >>> import tempfile
    >>> out = Path(tempfile.mkdtemp()) / "run"
    >>> with ResultWriter(out) as w:
    ...     w.json("summary.json", {"ok": True})
    ...     _ = w.commit()
    >>> sorted(p.name for p in out.iterdir())
    ['manifest.json', 'run.log', 'summary.json']
    """

    def __init__(self, out_dir: Path) -> None:
        self.out_dir = Path(os.path.realpath(out_dir))
        self._had_run = self.out_dir.is_dir() and any(self.out_dir.iterdir())
        self._tmp = folder.prepare_target(self.out_dir)
        self._names: list[str] = []
        self._manifest: dict[str, Any] = {}
        self._done = False
        self._runs: list[RunLog] = []
        # The command's own records; a run's come with its RunLog (made in this
        # process or a worker), so the ones a run already kept are skipped here.
        self._records = RecordCapture(skip_marked=True)
        logging.getLogger().addHandler(self._records)

    def path(self, name: str) -> Path:
        """Where to write ``name`` now (inside the hidden folder); registers it."""
        if not name or "/" in name or name.startswith(".") or name == MANIFEST:
            raise ResultsError(f"{self.out_dir}: {name!r} cannot be a file of a run")
        folder.fault_point()
        if name not in self._names:
            self._names.append(name)
        return self._tmp / name

    def write(self, name: str, fn: Callable[[Path], None]) -> None:
        """Call ``fn(path)`` to write ``name``."""
        fn(self.path(name))

    def json(self, name: str, data: Any) -> None:
        """Write ``data`` as JSON; for ``manifest.json`` keep it until :meth:`commit`."""
        if name == MANIFEST:
            self._manifest = dict(data)
            return
        try:
            write_json(self.path(name), data)
        except OSError as exc:
            raise self.write_failed(exc) from None

    def binary(self, name: str, data: bytes) -> None:
        """Write ``data`` as it is (a telemetry log)."""
        try:
            self.path(name).write_bytes(data)
        except OSError as exc:
            raise self.write_failed(exc) from None

    def text(self, name: str, text: str) -> None:
        """Write ``text`` as UTF-8 with LF line ends (flight.acmi)."""
        try:
            with self.path(name).open("w", encoding="utf-8", newline="\n") as f:
                f.write(text)
        except OSError as exc:
            raise self.write_failed(exc) from None

    def csv(self, name: str, header: Sequence[str], table: np.ndarray) -> None:
        """Write a numeric table with a header line (9 significant digits)."""
        path = self.path(name)
        try:
            with path.open("w", newline="") as f:
                f.write(",".join(header) + "\n")
                f.flush()
                folder.fault_point()
                np.savetxt(f, table, fmt="%.9g", delimiter=",")
        except OSError as exc:
            raise self.write_failed(exc) from None

    def write_failed(self, exc: OSError) -> ResultsError:
        """The one-line error of a write that failed: what the file system said, and that
        the folder's previous results (if any) are kept whole. The new files are discarded."""
        self._discard()
        kept = (f"the previous results in {self.out_dir} are kept whole" if self._had_run
                else f"nothing was written to {self.out_dir}")
        return ResultsError(f"{self.out_dir}: cannot write the results "
                            f"({exc.strerror or exc}); {kept}: free space (or raise the file "
                            "size limit) and run again")

    def add_logs(self, results: Sequence[RunResult]) -> None:
        """Put the records and fault tables of ``results`` into ``run.log``."""
        self._runs += [r.log for r in results if r.log is not None]

    @property
    def names(self) -> list[str]:
        """Files written so far (manifest.json, written at commit, not among them)."""
        return list(self._names)

    def commit(self) -> list[Path]:
        """Write run.log and the manifest, put the whole folder in place; return the final paths."""
        self._stop_capture()
        try:
            self.path(RUN_LOG).write_text(run_log_text(self._records.lines, self._runs))
            files = sorted({*self._names, MANIFEST})
            digests = {n: sha256_file(self._tmp / n) for n in sorted(self._names)}
            write_json(self._tmp / MANIFEST, {**self._manifest, "files": files,
                                              "sha256": digests})
        except OSError as exc:
            raise self.write_failed(exc) from None
        folder.fault_point()
        folder.commit_folder(self._tmp, self.out_dir)
        self._done = True
        return [self.out_dir / n for n in files]

    def _stop_capture(self) -> None:
        logging.getLogger().removeHandler(self._records)

    def _discard(self) -> None:
        self._stop_capture()
        if not self._done:
            shutil.rmtree(self._tmp, ignore_errors=True)

    def __enter__(self) -> ResultWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self._discard()
        if isinstance(exc, OSError) and exc.errno in WRITE_FAILURES:
            # A write of the block's own (a figure): one line, the previous run kept whole.
            raise self.write_failed(exc) from None


def run_key(result: RunResult) -> str:
    """``plant`` or ``plant-variant``: the name of a run inside one output folder."""
    v = result.scenario.variant
    return f"{result.plant}-{v}" if v else result.plant


def tlog_name(key: str, n_runs: int) -> str:
    """The telemetry log of run ``key`` among ``n_runs``: ``telemetry.tlog`` for a single
    run, ``telemetry_<key>.tlog`` for several (as the timeseries files)."""
    return TLOG if n_runs == 1 else f"telemetry_{key}.tlog"


def add_runs(writer: ResultWriter, results: Sequence[RunResult]) -> dict[str, RunEntry]:
    """Write one timeseries CSV and one ACMI recording per run; return the runs' summaries
    keyed by :func:`run_key`.

    A single run writes ``timeseries.csv`` and ``flight.acmi``; several write
    ``timeseries_<key>.csv`` and ``flight_<key>.acmi`` (:mod:`xrae_jsbsim.sim.acmi`);
    their logs go into ``run.log`` (:meth:`ResultWriter.add_logs`); a run that
    recorded its MAVLink frames (``result.tlog``) writes them to :func:`tlog_name`.
    """
    from xrae_jsbsim.sim.evaluation.summary_types import RunEntry

    writer.add_logs(results)
    summaries: dict[str, RunEntry] = {}
    for r in results:
        key = run_key(r)
        name = "timeseries.csv" if len(results) == 1 else f"timeseries_{key}.csv"
        writer.csv(name, timeseries_columns(r.agent_ids, has_frame(r)), timeseries_table(r))
        if r.tlog is not None:
            writer.binary(tlog_name(key, len(results)), r.tlog)
        writer.text(acmi_name(key, len(results)), run_acmi(r))
        summaries[key] = RunEntry.of(r.run_summary, name)
    return summaries
