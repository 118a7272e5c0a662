"""A design's built-in laws as a file: what ``xrae-jsbsim agent --design-file`` reads instead
of trimming and designing again.

Each external agent process designs the scenario's controller itself (the
same :func:`~xrae_jsbsim.sim.design.design` as an in-process run): about 1 s of
trim and design, and the 1.7 s of importing python-control that the design
needs. Four agents of one run design the same thing four times. A *law file*
holds what the built-in laws are made of (:class:`controllers.AgentLaw`'s
arguments for every agent: gains, trim, limits, neighbour policy, integral
action, wings-level regulator, internal model) and the initial references,
keyed by the design's key; an agent given one builds its law from it in
milliseconds, without python-control.

An agent is an untrusted process, and so is whoever wrote the file: nothing
in it is trusted until checked. :func:`read_law_file` uses a file only when
every check passes, and otherwise says why (the agent then designs, as
without the file):

- a regular file (not a symbolic link, FIFO or device), at most
  :data:`MAX_LAW_FILE_BYTES`, owned by the reader's user and writable by
  nobody else (as the run's token file: mode 0600 when written here);
- JSON of this format (:data:`LAW_FILE_FORMAT`) written by this package's
  version from the same sources: :func:`source_digest` (SHA-256 of every
  source file of ``controllers`` and ``xrae_jsbsim`` and of the aircraft
  data) must be the reader's own, so a file written by other code is never
  flown;
- its key must be the reader's own design key (:func:`key_text` of
  :func:`~xrae_jsbsim.sim.design.design_key` of the scenario the agent was
  given, overrides included): a file of another scenario, plant or override
  is never flown;
- only the classes the built-in laws are made of (:data:`_TYPES`) are built,
  with their own checks (``AgentLaw`` refuses gains that do not fit its
  states), every number finite, every array float64.

Plug-in controllers are never written nor read (their laws come from their factory).
"""

from __future__ import annotations

import contextlib
import dataclasses
import enum
import functools
import hashlib
import json
import math
import os
import stat
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from controllers.distributed import LocalGains
from controllers.errors import ControllersError
from controllers.integral import IntegralSpec
from controllers.interface import ControlLimits, TrimPoint
from controllers.lateral import LateralRegulator, LoopTiming
from controllers.law import AgentLaw, NeighbourPolicy, PolicyKind
from controllers.sampled import InternalModel
from xrae_jsbsim import __version__
from xrae_jsbsim.aircraft_data import aircraft_root
from xrae_jsbsim.errors import XraeError
from xrae_jsbsim.sim.design.service import Design, DesignKey
from xrae_jsbsim.sim.scenario import CONTROLLER_KINDS

__all__ = [
    "LAW_FILE_FORMAT",
    "MAX_LAW_FILE_BYTES",
    "LawFileError",
    "LawSet",
    "key_text",
    "law_set",
    "read_law_file",
    "source_digest",
    "write_law_file",
]

#: Format of the file (raised when its layout changes).
LAW_FILE_FORMAT = 1
#: Largest law file read [bytes] (a 100-agent grid's laws take about 0.3 MB).
MAX_LAW_FILE_BYTES = 8 * 1024 * 1024
#: The classes a law file may build, by name (nothing else is ever constructed).
_TYPES: dict[str, type] = {t.__name__: t for t in (
    LocalGains, TrimPoint, ControlLimits, NeighbourPolicy, IntegralSpec, LateralRegulator,
    LoopTiming, InternalModel)}


class LawFileError(XraeError):
    """A law file is not used or cannot be written; the message says why."""


@dataclass(frozen=True)
class LawSet:
    """What an agent flies, as read from a law file.

    Attributes
    ----------
    laws
        Fresh built-in laws, agents 1..N.
    limits
        The aircraft's control limits as the laws see them.
    references
        Initial height [m] and airspeed [m/s] references: the trim's.
    """

    laws: tuple[AgentLaw, ...]
    limits: ControlLimits
    references: tuple[float, float]


def key_text(key: DesignKey) -> str:
    """The design key as text: every field's ``repr``, the graph by its agents and links."""
    fields = ", ".join(f"{f.name}={getattr(key, f.name)!r}" for f in dataclasses.fields(key)
                       if f.name != "graph")
    return f"DesignKey({fields}) graph agents={key.graph.agents!r} edges={key.graph.edges!r}"


def _source_files() -> Iterator[Path]:
    import controllers
    import xrae_jsbsim

    for package in (controllers, xrae_jsbsim):
        yield from sorted(Path(str(package.__file__)).resolve().parent.rglob("*.py"))
    yield from sorted(p for p in aircraft_root().rglob("*") if p.is_file())


@functools.cache
def source_digest() -> str:
    """SHA-256 of the sources that design (both packages' modules, the aircraft data), read
    once per process: the code this process runs, not what the files became since."""
    h = hashlib.sha256()
    for path in _source_files():
        h.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()


def law_set(design: Design) -> LawSet | None:
    """The laws of ``design`` as a law file holds them; None for what it cannot hold (a
    plug-in, a law of another class)."""
    if design.is_plugin:
        return None
    laws = design.laws()
    if not all(type(law) is AgentLaw for law in laws):
        return None
    op = design.operating_point
    return LawSet(tuple(laws), design.limits, (float(op.height_m), float(op.airspeed_mps)))


# ------------------------------------------------------------------ encoding
def _encode(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        if value.dtype != np.float64:
            raise LawFileError(f"an array of {value.dtype}, not float64")
        return {"array": value.ravel().tolist(), "shape": list(value.shape)}
    if isinstance(value, enum.Enum):
        return {"enum": type(value).__name__, "value": value.value}
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        name = type(value).__name__
        if _TYPES.get(name) is not type(value):
            raise LawFileError(f"a {name} is not among the classes of a law file")
        return {"type": name, "fields": {f.name: _encode(getattr(value, f.name))
                                         for f in dataclasses.fields(value)}}
    if isinstance(value, (tuple, list)):
        return [_encode(v) for v in value]
    if isinstance(value, (bool, str)) or value is None:
        return value
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value)
    raise LawFileError(f"a {type(value).__name__} is not among the values of a law file")


def _law_arguments(law: AgentLaw) -> dict[str, Any]:
    return {"agent_id": law.agent_id, "gains": law.gains, "trim": law.trim,
            "limits": law.limits, "neighbour_policy": law.policy, "integral": law.integral,
            "lateral": law.lateral, "internal": law.internal}


def write_law_file(path: Path, design: Design) -> bool:
    """Write ``design``'s laws to ``path`` (mode 0600, replacing the file there, never
    through a symbolic link); False when the design has none a law file can hold.

    Raises
    ------
    LawFileError
        The file cannot be written (the message names the path and why).
    """
    laws = law_set(design)
    if laws is None:
        return False
    doc = {"format": LAW_FILE_FORMAT, "version": __version__, "sources": source_digest(),
           "key": key_text(design.key), "references": list(laws.references),
           "limits": _encode(laws.limits),
           "laws": [{k: _encode(v) for k, v in _law_arguments(law).items()}
                    for law in laws.laws]}
    text = json.dumps(doc, allow_nan=False, separators=(",", ":"))
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0),
                     stat.S_IRUSR | stat.S_IWUSR)
        with os.fdopen(fd, "w", encoding="ascii") as f:
            f.write(text)
        os.replace(tmp, path)  # atomic: a reader sees the old file or the whole new one
    except OSError as exc:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise LawFileError(f"{path}: cannot write the law file ({exc.strerror}); give a "
                           "path in a folder of yours") from None
    return True


# ------------------------------------------------------------------ decoding
def _decode(node: Any) -> Any:
    if isinstance(node, list):
        return tuple(_decode(v) for v in node)
    if isinstance(node, float) and not math.isfinite(node):
        raise LawFileError("a number that is not finite")
    if not isinstance(node, dict):
        return node
    if set(node) == {"array", "shape"}:
        values, shape = node["array"], tuple(node["shape"])
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
            raise LawFileError("an array holds a value that is not a number")
        if not all(isinstance(n, int) and n >= 0 for n in shape):
            raise LawFileError(f"an array's shape {list(shape)} is not a shape")
        out = np.array(values, dtype=np.float64)
        if out.size != math.prod(shape) or not np.isfinite(out).all():
            raise LawFileError("an array is not finite or does not fit its shape")
        return out.reshape(shape)
    if set(node) == {"enum", "value"}:
        if node["enum"] != PolicyKind.__name__:
            raise LawFileError(f"an enum {node['enum']!r} is not among those of a law file")
        return PolicyKind(node["value"])
    if set(node) == {"type", "fields"} and node["type"] in _TYPES and isinstance(
            node["fields"], dict):
        cls = _TYPES[node["type"]]
        names = {f.name for f in dataclasses.fields(cls)}
        if set(node["fields"]) != names:
            raise LawFileError(f"a {cls.__name__} with fields {sorted(node['fields'])}, not "
                               f"{sorted(names)}")
        return cls(**{k: _decode(v) for k, v in node["fields"].items()})
    raise LawFileError(f"an object {sorted(node)[:4]} that is not among those of a law file")


def _read_text(path: Path) -> str:
    """The file's text, after the checks on the file itself (module docstring)."""
    try:
        info = os.lstat(path)
        if not stat.S_ISREG(info.st_mode):
            raise LawFileError(f"{path}: not a regular file (a link, FIFO or device)")
        if info.st_uid != os.getuid() or info.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
            raise LawFileError(f"{path}: owned by another user or writable by others")
        if info.st_size > MAX_LAW_FILE_BYTES:
            raise LawFileError(f"{path}: {info.st_size} bytes, more than a law file holds")
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0))
        with os.fdopen(fd, "rb") as f:
            return f.read(MAX_LAW_FILE_BYTES + 1).decode("ascii")
    except OSError as exc:
        raise LawFileError(f"{path}: cannot read the law file ({exc.strerror})") from None
    except UnicodeDecodeError:
        raise LawFileError(f"{path}: not ASCII text") from None


def read_law_file(path: Path, key: DesignKey) -> LawSet:
    """The laws in ``path`` if it holds the design of ``key`` and passes every check.

    Raises
    ------
    LawFileError
        The file is not used; the message says why (module docstring).
    """
    try:
        doc = json.loads(_read_text(path))
    except ValueError:
        raise LawFileError(f"{path}: not JSON") from None
    if not isinstance(doc, dict) or doc.get("format") != LAW_FILE_FORMAT:
        raise LawFileError(f"{path}: not a law file of format {LAW_FILE_FORMAT}")
    if doc.get("version") != __version__ or doc.get("sources") != source_digest():
        raise LawFileError(f"{path}: written by other code (another version or sources)")
    if doc.get("key") != key_text(key):
        raise LawFileError(f"{path}: the design of another scenario, plant or override")
    if key.controller.kind not in CONTROLLER_KINDS:
        raise LawFileError(f"{path}: a plug-in controller's laws come from its factory")
    try:
        laws = tuple(AgentLaw(**{k: _decode(v) for k, v in law.items()})
                     for law in doc["laws"])
        limits = _decode(doc["limits"])
        h, v = (float(x) for x in doc["references"])
    except LawFileError as exc:
        raise LawFileError(f"{path}: malformed ({exc})") from None
    except (KeyError, TypeError, ValueError, AttributeError, ControllersError) as exc:
        raise LawFileError(f"{path}: malformed ({type(exc).__name__}: {exc})") from None
    if tuple(law.agent_id for law in laws) != key.graph.agents:
        raise LawFileError(f"{path}: laws of agents {[law.agent_id for law in laws]}, not "
                           f"{list(key.graph.agents)}")
    if not isinstance(limits, ControlLimits) or not (math.isfinite(h) and math.isfinite(v)):
        raise LawFileError(f"{path}: malformed (limits or references)")
    return LawSet(laws, limits, (h, v))
