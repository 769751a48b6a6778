"""`reefglider-gcs mission upload|download|clear|show`: the MAVLink mission protocol, GCS side.

Upload (devguide mission service, reference 4.1): MISSION_COUNT, then one MISSION_ITEM_INT for
each MISSION_REQUEST_INT (or legacy MISSION_REQUEST) the vehicle sends, in whatever order it
asks, until its MISSION_ACK. The count is resent while no item has been requested (as
QGroundControl does). A MISSION_ACK error names the item the vehicle was validating: the last
one sent. Download: MISSION_REQUEST_LIST, MISSION_COUNT, MISSION_REQUEST_INT for each seq
(resent when an answer is lost), then MISSION_ACK(ACCEPTED). Clear: MISSION_CLEAR_ALL, answered
by MISSION_ACK.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
from pathlib import Path

from gcs_scripts.formats import read_mission, write_mission
from gcs_scripts.link import GcsError, Link, Message, enum_name, mavlink
from gcs_scripts.mission_files import Item, MissionFileError, describe
from gcs_scripts.progress import Progress, progress_line
from gcs_scripts.setpoints import explain
from gcs_scripts.signing_cmd import signing_key

MISSION_TYPE = mavlink.MAV_MISSION_TYPE_MISSION


def _ours(link: Link) -> Callable[[Message], bool]:
    """Messages of mission type 0 addressed to this tool (or to everyone)."""
    me = link.mav.srcSystem

    def accept(msg: Message) -> bool:
        return bool(getattr(msg, "mission_type", MISSION_TYPE) == MISSION_TYPE
                    and getattr(msg, "target_system", 0) in (0, me))

    return accept


def upload(link: Link, items: Sequence[Item], progress: Progress) -> None:
    """Upload the items to the vehicle.

    Raises:
        GcsError: the vehicle refused the mission or an item (naming it and the
            MAV_MISSION_RESULT), asked for an item out of range, or went silent.
    """
    vehicle = link.vehicle
    count = len(items)
    ours = _ours(link)

    def send_count() -> None:
        link.mav.mission_count_send(vehicle.system, vehicle.component, count, MISSION_TYPE)

    send_count()
    last_sent: int | None = None
    requested: set[int] = set()
    while True:
        resend = send_count if not requested else None
        msg = link.receive(["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"],
                           link.deadline(), ours, resend=resend)
        if msg is None:
            if not requested:
                raise GcsError(f"vehicle did not request any item within {link.timeout_s:g} s")
            raise GcsError(f"vehicle stopped after requesting {len(requested)} of {count} items "
                           f"(no request or ACK within {link.timeout_s:g} s)")
        if msg.get_type() == "MISSION_ACK":
            result = int(msg.type)
            name = enum_name("MAV_MISSION_RESULT", result)
            if result == mavlink.MAV_MISSION_ACCEPTED:
                if len(requested) < count:
                    raise GcsError(f"vehicle accepted after only {len(requested)} of {count} items")
                return
            if last_sent is None:
                raise GcsError(f"vehicle refused the mission of {count} items: {name}")
            item = items[last_sent]
            raise GcsError(f"vehicle refused item {item.seq} ({item.command_name()}): {name}")
        seq = int(msg.seq)
        if not 0 <= seq < count:
            raise GcsError(f"vehicle requested item {seq} of a {count}-item mission")
        item = items[seq]
        link.mav.mission_item_int_send(
            vehicle.system, vehicle.component, seq, item.frame, item.command, item.current,
            item.autocontinue, item.param1, item.param2, item.param3, item.param4, item.x,
            item.y, item.z, MISSION_TYPE,
        )
        last_sent = seq
        requested.add(seq)
        progress(len(requested), count)


def download(link: Link, progress: Progress) -> list[Item]:
    """Download the vehicle's mission.

    Raises:
        GcsError: the vehicle did not answer, or answered with a MISSION_ACK error.
    """
    vehicle = link.vehicle
    ours = _ours(link)

    def request_list() -> None:
        link.mav.mission_request_list_send(vehicle.system, vehicle.component, MISSION_TYPE)

    request_list()
    msg = link.receive(["MISSION_COUNT", "MISSION_ACK"], link.deadline(), ours,
                       resend=request_list)
    if msg is None:
        raise GcsError(f"no MISSION_COUNT within {link.timeout_s:g} s")
    _raise_on_ack(msg, "the mission list")
    count = int(msg.count)
    items: list[Item] = []
    for seq in range(count):
        def request(seq: int = seq) -> None:
            link.mav.mission_request_int_send(vehicle.system, vehicle.component, seq,
                                              MISSION_TYPE)

        def is_item(m: Message, seq: int = seq) -> bool:
            return ours(m) and (m.get_type() == "MISSION_ACK" or int(m.seq) == seq)

        request()
        msg = link.receive(["MISSION_ITEM_INT", "MISSION_ACK"], link.deadline(), is_item,
                           resend=request)
        if msg is None:
            raise GcsError(f"no MISSION_ITEM_INT {seq} within {link.timeout_s:g} s")
        _raise_on_ack(msg, f"item {seq}")
        items.append(Item(seq, int(msg.frame), int(msg.command), int(msg.current),
                          int(msg.autocontinue), float(msg.param1), float(msg.param2),
                          float(msg.param3), float(msg.param4), int(msg.x), int(msg.y),
                          float(msg.z)))
        progress(seq + 1, count)
    link.mav.mission_ack_send(vehicle.system, vehicle.component, mavlink.MAV_MISSION_ACCEPTED,
                              MISSION_TYPE)
    return items


def _raise_on_ack(msg: Message, what: str) -> None:
    if msg.get_type() == "MISSION_ACK":
        raise GcsError(f"vehicle answered the request for {what} with "
                       f"{enum_name('MAV_MISSION_RESULT', int(msg.type))}")


def clear(link: Link) -> None:
    """Clear the vehicle's mission.

    Raises:
        GcsError: no MISSION_ACK, or one that is not ACCEPTED.
    """
    vehicle = link.vehicle

    def send() -> None:
        link.mav.mission_clear_all_send(vehicle.system, vehicle.component, MISSION_TYPE)

    send()
    msg = link.receive(["MISSION_ACK"], link.deadline(), _ours(link), resend=send)
    if msg is None:
        raise GcsError(f"no MISSION_ACK to MISSION_CLEAR_ALL within {link.timeout_s:g} s")
    if int(msg.type) != mavlink.MAV_MISSION_ACCEPTED:
        raise GcsError(f"vehicle refused to clear: {enum_name('MAV_MISSION_RESULT', msg.type)}")


# ---------------------------------------------------------------------------------------------
# The subcommands.


def _open(args: argparse.Namespace) -> Link:
    link = Link(args.connect, args.source_system, args.timeout, signing_key(args))
    link.wait_vehicle()
    return link


def run_upload(args: argparse.Namespace) -> int:
    """Upload FILE; print what was accepted."""
    items = read_mission(Path(args.file))
    with _open(args) as link, progress_line("uploading item") as progress:
        upload(link, items, progress)
    print(f"vehicle accepted {len(items)} items from {args.file}")
    return 0


def run_download(args: argparse.Namespace) -> int:
    """Download into FILE (format from its extension)."""
    with _open(args) as link, progress_line("downloading item") as progress:
        items = download(link, progress)
    try:
        write_mission(items, Path(args.file), title="downloaded from the vehicle")
    except MissionFileError as exc:
        raise GcsError(f"{exc}; download into a .plan or .waypoints file instead") from exc
    print(f"wrote {len(items)} items to {args.file}")
    return 0


def run_clear(args: argparse.Namespace) -> int:
    """Clear the stored mission."""
    with _open(args) as link:
        clear(link)
    print("vehicle mission cleared")
    return 0


def run_show(args: argparse.Namespace) -> int:
    """Print FILE's items, or with no FILE the vehicle's."""
    if args.file:
        items = read_mission(Path(args.file))
        source = args.file
    else:
        with _open(args) as link, progress_line("downloading item") as progress:
            items = download(link, progress)
        source = "the vehicle"
    print(f"{len(items)} items in {source}")
    for item in items:
        words = explain(item)
        print(describe(item) + (f"  ({words})" if words else ""))
    return 0


def run_convert(args: argparse.Namespace) -> int:
    """Convert a mission file into another format (offline)."""
    items = read_mission(Path(args.file))
    write_mission(items, Path(args.output), title=f"converted from {Path(args.file).name}")
    print(f"wrote {len(items)} items to {args.output}")
    return 0


def add_parsers(sub: argparse._SubParsersAction[argparse.ArgumentParser],
                common: argparse.ArgumentParser) -> None:
    """Register `mission upload|download|clear|show`."""
    mission = sub.add_parser("mission", help="upload, download, clear, show or convert missions",
                             description="Mission transfer and files.")
    verbs = mission.add_subparsers(dest="verb", required=True, metavar="VERB")
    specs: list[tuple[str, str, str, Callable[[argparse.Namespace], int], str]] = [
        ("upload", "upload FILE (.toml, .plan, .waypoints, .txt) to the vehicle",
         "reefglider-gcs mission upload missions/depth_hold.toml --connect udpin:0.0.0.0:14550",
         run_upload, "file"),
        ("download", "download the vehicle's mission into FILE (format from the extension)",
         "reefglider-gcs mission download onboard.plan", run_download, "file"),
        ("clear", "clear the vehicle's mission", "reefglider-gcs mission clear", run_clear, ""),
        ("show", "print FILE's items, or the vehicle's without FILE",
         "reefglider-gcs mission show missions/yaw.waypoints", run_show, "file?"),
        ("convert", "convert FILE into OUT's format (no vehicle needed)",
         "reefglider-gcs mission convert missions/yaw.toml yaw.plan", run_convert, "file out"),
    ]
    for name, text, example, func, arg in specs:
        p = verbs.add_parser(name, parents=[common], help=text, description=text,
                             epilog=f"example: {example}",
                             formatter_class=argparse.RawDescriptionHelpFormatter)
        if arg == "file":
            p.add_argument("file", metavar="FILE")
        elif arg == "file out":
            p.add_argument("file", metavar="FILE")
            p.add_argument("output", metavar="OUT")
        elif arg == "file?":
            p.add_argument("file", metavar="FILE", nargs="?")
        p.set_defaults(func=func)
