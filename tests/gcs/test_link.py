"""The tools' MAVLink link on `udpin:`, as the daemon's `udpout:` ground-station ports need it."""

from __future__ import annotations

import socket

from gcs_scripts.link import Link, mavlink
from tests.clients.vehicle import free_udp_port


def test_a_tool_on_udpin_announces_itself_as_soon_as_the_vehicle_is_found() -> None:
    """Before the vehicle's first frame a udpin: link has nowhere to send its heartbeat; the
    tool's first HEARTBEAT (MAV_TYPE_GCS) must go out when the vehicle is found, not a second
    later: a disarm done within that second would otherwise never be heard as a ground
    station, and a GCS failsafe it should clear stays active."""
    port = free_udp_port()
    with Link(f"udpin:127.0.0.1:{port}", source_system=255, timeout_s=2.0) as link, \
            socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as vehicle:
        vehicle.settimeout(2.0)
        mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
        vehicle.sendto(mav.heartbeat_encode(mavlink.MAV_TYPE_SUBMARINE,
                                            mavlink.MAV_AUTOPILOT_GENERIC, 0, 19,
                                            mavlink.MAV_STATE_STANDBY).pack(mav),
                       ("127.0.0.1", port))
        assert link.wait_vehicle().system == 1
        parser = mavlink.MAVLink(None)
        data, _ = vehicle.recvfrom(1024)
        heard = parser.parse_buffer(data)
    assert heard is not None and [m.get_type() for m in heard] == ["HEARTBEAT"]
    assert heard[0].type == mavlink.MAV_TYPE_GCS and heard[0].get_srcSystem() == 255
