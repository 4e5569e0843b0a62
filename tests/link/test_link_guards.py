"""The link's guards: who may take over a udpin peer, and a stalled stream."""

import asyncio
import socket

from pymavlink.dialects.v20 import ardupilotmega as mav

from flyer.link.mavlink import MavlinkEndpoint
from flyer.link.url import parse_link_url


def _packet(sysid: int) -> bytes:
    codec = mav.MAVLink(None, srcSystem=sysid, srcComponent=1)
    return codec.heartbeat_encode(mav.MAV_TYPE_QUADROTOR, 3, 0, 4, 3).pack(codec)


def test_a_stray_system_cannot_steal_the_udpin_peer():
    sent_to = []
    ep = MavlinkEndpoint(
        parse_link_url("udpin:127.0.0.1:0"), source_system=255, source_component=190,
        on_message=lambda m, t: None, peer_filter=lambda m: m.get_srcSystem() == 1,
    )

    class Transport:
        def sendto(self, data, addr):
            sent_to.append(addr)

    ep._transport = Transport()  # the datagram transport, without a socket
    ep._feed(_packet(1), udp_from=("127.0.0.1", 1111))
    ep._feed(_packet(7), udp_from=("127.0.0.1", 2222))  # another system speaks
    ep.send_bytes(b"x")
    assert sent_to == [("127.0.0.1", 1111)]  # still the vehicle's address
    ep._feed(_packet(1), udp_from=("127.0.0.1", 3333))  # the vehicle moved (a reboot)
    ep.send_bytes(b"x")
    assert sent_to[-1] == ("127.0.0.1", 3333)


async def test_a_stalled_tcp_link_drops_setpoints_instead_of_queueing_them():
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(1)
    server.setblocking(False)
    port = server.getsockname()[1]
    ep = MavlinkEndpoint(parse_link_url(f"tcp:127.0.0.1:{port}"), source_system=255,
                         source_component=190, on_message=lambda m, t: None)
    await ep.open()
    peer, _ = server.accept()  # accepted, never read: the far end stalls
    try:
        msg = ep.mav.set_position_target_local_ned_encode(
            0, 1, 1, 8, 1479, 0, 0, 0, 12.0, 0, 0, 0, 0, 0, 0, 0.1)
        for _ in range(200_000):  # ~10 MB: more than the kernel's buffers hold
            ep.send(msg)
            if ep.stats.send_backlogged:
                break
        assert ep.stats.send_backlogged > 0
        # what is queued in flyer stays bounded: under a couple of packets over the limit
        assert ep._transport.get_write_buffer_size() < 1024 + 200
    finally:
        peer.close()
        server.close()
        await ep.close()
        await asyncio.sleep(0)


def test_a_stalled_tcp_link_drops_setpoints_on_uvloop_too():
    # uvloop's transports are not asyncio.WriteTransport: the guard must not rely on it
    from flyer.link import runtime

    runtime.run(test_a_stalled_tcp_link_drops_setpoints_instead_of_queueing_them, "uvloop")
