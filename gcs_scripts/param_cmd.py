"""`reefglider-gcs param show|get|set|save|load` and the `.param` file format.

The file format is the one Mission Planner writes and MAVProxy reads (pymavlink `mavparm.load`
turns commas into spaces): one `NAME,VALUE` per line, `#` starts a comment. This tool writes
REAL32 values in the shortest form that reads back to the same float32, and reads either
separator; every line it cannot use is an error naming the line.

Values on the wire (reference 3.2/3.3): a generic vehicle encodes integer parameter types
byte-wise in the float; ArduPilot (MAV_AUTOPILOT_ARDUPILOTMEGA) C-casts. ReefGlider exposes
every parameter as REAL32, for which both are the same. A set is confirmed by the echoed
PARAM_VALUE; a refusal is reported with the PARAM_ERROR reason when the vehicle sends one, else
with the old value it echoed.
"""

from __future__ import annotations

import argparse
import fnmatch
import math
import struct
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gcs_scripts.link import GcsError, Link, Message, enum_name, mavlink
from gcs_scripts.signing_cmd import signing_key

PARAM_NAME_MAX = 16
MISSING_BATCH = 10
QUIET_BEFORE_RETRY_S = 1.0
PARAM_ERROR_GRACE_S = 0.5

_INT_FORMATS = {
    mavlink.MAV_PARAM_TYPE_UINT8: ">xxxB",
    mavlink.MAV_PARAM_TYPE_INT8: ">xxxb",
    mavlink.MAV_PARAM_TYPE_UINT16: ">xxH",
    mavlink.MAV_PARAM_TYPE_INT16: ">xxh",
    mavlink.MAV_PARAM_TYPE_UINT32: ">I",
    mavlink.MAV_PARAM_TYPE_INT32: ">i",
}


class ParamFileError(GcsError):
    """A `.param` file that cannot be used; the message names the file and line."""


@dataclass(frozen=True, slots=True)
class ParamValue:
    """One parameter as the vehicle reported it."""

    name: str
    value: float
    param_type: int
    index: int


@dataclass(frozen=True, slots=True)
class FileEntry:
    """One `NAME,VALUE` line of a `.param` file."""

    name: str
    value: float
    line: int


# ---------------------------------------------------------------------------------------------
# The file format.


def format_value(value: float, param_type: int = mavlink.MAV_PARAM_TYPE_REAL32) -> str:
    """The text of a value: integers plainly, REAL32 as the shortest float32 form."""
    if param_type in _INT_FORMATS:
        return str(int(value))
    return str(np.format_float_positional(np.float32(value), trim="-", unique=True))


def write_param_file(params: Sequence[ParamValue], header: str = "") -> str:
    """The `.param` text for the parameters, sorted by name."""
    lines = [f"# {header}"] if header else []
    for p in sorted(params, key=lambda p: p.name):
        lines.append(f"{p.name},{format_value(p.value, p.param_type)}")
    return "\n".join(lines) + "\n"


def read_param_file(text: str, name: str = "<param>") -> list[FileEntry]:
    """The entries of a `.param` file (comma or whitespace separated; `#` comments).

    Raises:
        ParamFileError: naming the line, for a line without exactly a name and a number, a name
            longer than 16 characters, a value that is not a finite number, or a repeated name.
    """
    entries: list[FileEntry] = []
    seen: dict[str, int] = {}
    for line_no, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        fields = line.replace(",", " ").split()
        where = f"{name}: line {line_no}"
        if len(fields) != 2:
            raise ParamFileError(f"{where}: expected NAME,VALUE, found {line!r}")
        param, text_value = fields[0].upper(), fields[1]
        if len(param) > PARAM_NAME_MAX:
            raise ParamFileError(f"{where}: name {param} is longer than 16 characters")
        try:
            value = (float(int(text_value, 16)) if text_value.lower().startswith("0x")
                     else float(text_value))
        except ValueError as exc:
            raise ParamFileError(f"{where}: value {text_value!r} is not a number") from exc
        if not math.isfinite(value):
            raise ParamFileError(f"{where}: value {text_value!r} is not finite")
        if param in seen:
            raise ParamFileError(f"{where}: {param} already set on line {seen[param]}")
        seen[param] = line_no
        entries.append(FileEntry(param, value, line_no))
    return entries


# ---------------------------------------------------------------------------------------------
# The wire.


def _c_cast(link: Link) -> bool:
    return bool(link.vehicle.autopilot == mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA)


def decode(link: Link, msg: Message) -> ParamValue:
    """A PARAM_VALUE as a ParamValue (byte-wise or C-cast integers, see the module doc)."""
    value = float(msg.param_value)
    fmt = _INT_FORMATS.get(int(msg.param_type))
    if fmt is not None and not _c_cast(link):
        value = float(struct.unpack(fmt, struct.pack(">f", value))[0])
    return ParamValue(_name(msg.param_id), value, int(msg.param_type), int(msg.param_index))


def encode(link: Link, value: float, param_type: int) -> float:
    """The float PARAM_SET carries for `value` of `param_type`."""
    fmt = _INT_FORMATS.get(param_type)
    if fmt is None or _c_cast(link):
        return value
    return float(struct.unpack(">f", struct.pack(fmt, int(value)))[0])


def _name(param_id: str | bytes) -> str:
    if isinstance(param_id, bytes):
        param_id = param_id.decode("ascii", "replace")
    return param_id.rstrip("\x00")


def _same(a: float, b: float, param_type: int) -> bool:
    if param_type in _INT_FORMATS:
        return int(a) == int(b)
    return bool(np.float32(a) == np.float32(b))


def fetch_all(link: Link) -> dict[str, ParamValue]:
    """Every parameter of the vehicle's autopilot component.

    Missing indices are requested by index after a quiet second, as QGroundControl does.

    Raises:
        GcsError: no PARAM_VALUE at all, or indices still missing after the time-out.
    """
    vehicle = link.vehicle
    link.mav.param_request_list_send(vehicle.system, vehicle.component)
    by_index: dict[int, ParamValue] = {}
    count: int | None = None
    give_up = link.deadline()
    while count is None or len(by_index) < count:
        now = time.monotonic()
        if now >= give_up:
            if count is None:
                raise GcsError(f"no PARAM_VALUE within {link.timeout_s:g} s")
            raise GcsError(f"got {len(by_index)} of {count} parameters; "
                           f"{count - len(by_index)} never came")
        msg = link.receive(["PARAM_VALUE"], min(give_up, now + QUIET_BEFORE_RETRY_S),
                           lambda m: m.get_srcComponent() == vehicle.component)
        if msg is None:
            if count is None:
                link.mav.param_request_list_send(vehicle.system, vehicle.component)
                continue
            missing = [i for i in range(count) if i not in by_index][:MISSING_BATCH]
            for index in missing:
                link.mav.param_request_read_send(vehicle.system, vehicle.component, b"", index)
            continue
        count = int(msg.param_count)
        if 0 <= msg.param_index < count:
            by_index[int(msg.param_index)] = decode(link, msg)
            give_up = link.deadline()
    return {p.name: p for p in by_index.values()}


def read_one(link: Link, name: str) -> ParamValue:
    """One parameter by name.

    Raises:
        GcsError: the vehicle says it does not exist (PARAM_ERROR) or does not answer.
    """
    vehicle = link.vehicle
    wanted = name.upper()

    def send() -> None:
        link.mav.param_request_read_send(vehicle.system, vehicle.component,
                                         wanted.encode("ascii"), -1)

    send()
    msg = link.receive(["PARAM_VALUE", "PARAM_ERROR"], link.deadline(),
                       lambda m: _name(m.param_id).upper() == wanted, resend=send,
                       resend_every_s=QUIET_BEFORE_RETRY_S)
    if msg is None:
        raise GcsError(f"no answer for parameter {wanted} within {link.timeout_s:g} s "
                       "(no such parameter?)")
    if msg.get_type() == "PARAM_ERROR":
        raise GcsError(f"{wanted}: {enum_name('MAV_PARAM_ERROR', int(msg.error))}")
    return decode(link, msg)


@dataclass(frozen=True, slots=True)
class SetResult:
    """What the vehicle did with a PARAM_SET."""

    accepted: bool
    value: float  # the value the vehicle now holds
    reason: str  # why it refused ("" when accepted)


def set_one(link: Link, current: ParamValue, value: float) -> SetResult:
    """Set a parameter whose current value and type are known; never raises on refusal.

    Raises:
        GcsError: the vehicle answered neither PARAM_VALUE nor PARAM_ERROR.
    """
    vehicle = link.vehicle
    wire = encode(link, value, current.param_type)

    def send() -> None:
        link.mav.param_set_send(vehicle.system, vehicle.component,
                                current.name.encode("ascii"), wire, current.param_type)

    def about_it(m: Message) -> bool:
        return _name(m.param_id).upper() == current.name

    send()
    msg = link.receive(["PARAM_VALUE", "PARAM_ERROR"], link.deadline(), about_it, resend=send,
                       resend_every_s=QUIET_BEFORE_RETRY_S)
    if msg is None:
        raise GcsError(f"no echo for {current.name} within {link.timeout_s:g} s")
    if msg.get_type() == "PARAM_ERROR":
        return SetResult(False, current.value, enum_name("MAV_PARAM_ERROR", int(msg.error)))
    echoed = decode(link, msg)
    if _same(echoed.value, value, current.param_type):
        return SetResult(True, echoed.value, "")
    grace = time.monotonic() + min(PARAM_ERROR_GRACE_S, link.timeout_s)
    error = link.receive(["PARAM_ERROR"], grace, about_it)
    if error is not None:
        return SetResult(False, echoed.value, enum_name("MAV_PARAM_ERROR", int(error.error)))
    shown = format_value(echoed.value, echoed.param_type)
    return SetResult(False, echoed.value, f"the vehicle kept {shown}")


# ---------------------------------------------------------------------------------------------
# The subcommands.


def _open(args: argparse.Namespace) -> Link:
    link = Link(args.connect, args.source_system, args.timeout, signing_key(args))
    link.wait_vehicle()
    return link


def run_show(args: argparse.Namespace) -> int:
    """Print the parameters matching PATTERN (glob, case-insensitive)."""
    with _open(args) as link:
        params = fetch_all(link)
    pattern = (args.pattern or "*").upper()
    shown = [p for name, p in sorted(params.items()) if fnmatch.fnmatchcase(name, pattern)]
    for p in shown:
        print(f"{p.name:16s} {format_value(p.value, p.param_type)}")
    if not shown:
        raise GcsError(f"no parameter matches {pattern} (of {len(params)})")
    return 0


def run_get(args: argparse.Namespace) -> int:
    """Print one parameter."""
    with _open(args) as link:
        p = read_one(link, args.name)
    print(f"{p.name} = {format_value(p.value, p.param_type)}")
    return 0


def _parse_value(text: str) -> float:
    try:
        value = float(int(text, 16)) if text.lower().startswith("0x") else float(text)
    except ValueError as exc:
        raise GcsError(f"value {text!r} is not a number") from exc
    if not math.isfinite(value):
        raise GcsError(f"value {text!r} is not finite")
    return value


def run_set(args: argparse.Namespace) -> int:
    """Set one parameter and say what the vehicle answered."""
    value = _parse_value(args.value)
    with _open(args) as link:
        current = read_one(link, args.name)
        result = set_one(link, current, value)
    old = format_value(current.value, current.param_type)
    if not result.accepted:
        raise GcsError(f"vehicle refused {current.name} = {args.value}: {result.reason}")
    print(f"{current.name}: {old} -> {format_value(result.value, current.param_type)}")
    return 0


def run_save(args: argparse.Namespace) -> int:
    """Save every parameter to FILE."""
    with _open(args) as link:
        params = fetch_all(link)
        system = link.vehicle.system
    text = write_param_file(list(params.values()),
                            f"reefglider-gcs param save: {len(params)} parameters of "
                            f"system {system}")
    try:
        Path(args.file).write_text(text, encoding="utf-8")
    except OSError as exc:
        raise GcsError(f"{args.file}: {exc.strerror}") from exc
    print(f"saved {len(params)} parameters to {args.file}")
    return 0


def load(link: Link, entries: Sequence[FileEntry], report: Callable[[str], None],
         name: str) -> int:
    """Set every entry that differs from the vehicle's value; report each one.

    Returns:
        The number of entries the vehicle refused or does not know.
    """
    params = fetch_all(link)
    changed = unchanged = refused = 0
    for entry in entries:
        where = f"{name}:{entry.line}"
        current = params.get(entry.name)
        if current is None:
            report(f"{where}: {entry.name}: no such parameter on the vehicle")
            refused += 1
            continue
        if _same(current.value, entry.value, current.param_type):
            unchanged += 1
            continue
        result = set_one(link, current, entry.value)
        old = format_value(current.value, current.param_type)
        new = format_value(entry.value, current.param_type)
        if result.accepted:
            report(f"{entry.name}: {old} -> {new}")
            changed += 1
        else:
            report(f"{where}: {entry.name} = {new} refused: {result.reason}")
            refused += 1
    report(f"{changed} changed, {unchanged} already equal, {refused} refused")
    return refused


def run_load(args: argparse.Namespace) -> int:
    """Load FILE; report each change and each refusal."""
    path = Path(args.file)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise GcsError(f"{path}: {exc.strerror}") from exc
    entries = read_param_file(text, str(path))
    with _open(args) as link:
        refused = load(link, entries, print, str(path))
    if refused:
        print(f"reefglider-gcs: {refused} of {len(entries)} values refused", file=sys.stderr)
        return 1
    return 0


def add_parsers(sub: argparse._SubParsersAction[argparse.ArgumentParser],
                common: argparse.ArgumentParser) -> None:
    """Register `param show|get|set|save|load`."""
    param = sub.add_parser("param", help="show, get, set, save or load parameters",
                           description="Vehicle parameters.")
    verbs = param.add_subparsers(dest="verb", required=True, metavar="VERB")

    def verb(name: str, text: str, example: str,
             func: Callable[[argparse.Namespace], int]) -> argparse.ArgumentParser:
        p = verbs.add_parser(name, parents=[common], help=text, description=text,
                             epilog=f"example: {example}",
                             formatter_class=argparse.RawDescriptionHelpFormatter)
        p.set_defaults(func=func)
        return p

    verb("show", "print parameters matching PATTERN (glob, default *)",
         "reefglider-gcs param show 'DEPTH_*'", run_show).add_argument(
        "pattern", metavar="PATTERN", nargs="?")
    verb("get", "print one parameter", "reefglider-gcs param get MIS_END_ACTION",
         run_get).add_argument("name", metavar="NAME")
    p = verb("set", "set one parameter; prints old -> new or the vehicle's reason",
             "reefglider-gcs param set MIS_END_ACTION 1", run_set)
    p.add_argument("name", metavar="NAME")
    p.add_argument("value", metavar="VALUE")
    verb("save", "save all parameters to FILE (.param: NAME,VALUE lines)",
         "reefglider-gcs param save before-dive.param", run_save).add_argument(
        "file", metavar="FILE")
    verb("load", "set the parameters in FILE that differ; report every refusal",
         "reefglider-gcs param load before-dive.param", run_load).add_argument(
        "file", metavar="FILE")
