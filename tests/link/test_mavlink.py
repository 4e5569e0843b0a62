"""The link layer over real loopback sockets and a pseudo-terminal."""

import asyncio
import os
import random
import tty

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from flyer.link.mavlink import LinkError, MavlinkEndpoint
from flyer.link.url import parse_link_url


def _endpoint(url: str, got: list, sysid: int = 255) -> MavlinkEndpoint:
    return MavlinkEndpoint(
        parse_link_url(url),
        source_system=sysid,
        source_component=190,
        on_message=lambda m, t: got.append((m, t)),
    )


async def _until(pred, timeout_s: float = 3.0) -> None:
    loop = asyncio.get_running_loop()
    end = loop.time() + timeout_s
    while not pred():
        if loop.time() > end:
            raise AssertionError("condition not reached")
        await asyncio.sleep(0.01)


@pytest.mark.parametrize(("listen", "client"), [("udpin", "udpout"), ("tcpin", "tcp")])
async def test_exchange_both_ways(listen, client):
    got_a, got_b = [], []
    a = _endpoint(f"{listen}:127.0.0.1:0", got_a, sysid=1)
    await a.open()
    b = _endpoint(f"{client}:127.0.0.1:{a.local_port}", got_b)
    tasks = [asyncio.create_task(a.run()), asyncio.create_task(b.run())]
    try:
        assert await b.wait_connected(2)
        b.send(b.mav.heartbeat_encode(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0))
        await _until(lambda: got_a)
        # the listener answers whoever spoke last
        a.send(a.mav.heartbeat_encode(mav.MAV_TYPE_QUADROTOR, 3, 0, 4, 3))
        await _until(lambda: got_b)
        msg, t_rx = got_b[0]
        assert msg.get_type() == "HEARTBEAT" and msg.custom_mode == 4
        assert msg.get_srcSystem() == 1
        assert t_rx > 0
        assert a.stats.packets_in == 1 and b.stats.packets_out == 1
    finally:
        for t in tasks:
            t.cancel()
        await asyncio.gather(*tasks, return_exceptions=True)


async def test_garbage_is_counted_never_raised():
    got = []
    a = _endpoint("udpin:127.0.0.1:0", got, sysid=1)
    await a.open()
    b = _endpoint(f"udpout:127.0.0.1:{a.local_port}", [])
    tasks = [asyncio.create_task(a.run()), asyncio.create_task(b.run())]
    try:
        await b.wait_connected(2)
        good = b.mav.heartbeat_encode(6, 8, 0, 0, 0).pack(b.mav)
        corrupt = bytearray(good)
        corrupt[-1] ^= 0xFF  # break the CRC
        b.send_bytes(bytes(corrupt))
        b.send_bytes(random.Random(7).randbytes(300))
        b.send_bytes(good)
        await _until(lambda: got)
        await asyncio.sleep(0.05)
        assert [m.get_type() for m, _ in got] == ["HEARTBEAT"]
        assert a.stats.bad_packets >= 1
    finally:
        for t in tasks:
            t.cancel()
        await asyncio.gather(*tasks, return_exceptions=True)


async def test_send_without_peer_is_dropped_and_counted():
    a = _endpoint("udpin:127.0.0.1:0", [], sysid=1)
    await a.open()
    assert not a.send(a.mav.heartbeat_encode(6, 8, 0, 0, 0))
    assert a.stats.send_dropped == 1
    await a.close()


async def test_unreachable_tcp_is_a_clear_link_error():
    import socket

    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    ep = _endpoint(f"tcp:127.0.0.1:{port}", [])
    with pytest.raises(LinkError, match=f"tcp:127.0.0.1:{port}"):
        await ep.open()


async def test_serial_over_a_pty():
    master, slave = os.openpty()
    tty.setraw(slave)
    got = []
    ep = _endpoint(f"serial:{os.ttyname(slave)}:57600", got, sysid=1)
    task = asyncio.create_task(ep.run())
    try:
        await ep.wait_connected(2)
        codec = mav.MAVLink(None, srcSystem=1, srcComponent=1)
        os.write(master, codec.heartbeat_encode(2, 3, 0, 4, 3).pack(codec))
        await _until(lambda: got)
        assert got[0][0].get_type() == "HEARTBEAT"
        ep.send(ep.mav.heartbeat_encode(6, 8, 0, 0, 0))
        await asyncio.sleep(0.05)
        data = os.read(master, 1024)
        parsed = mav.MAVLink(None).parse_buffer(data)
        assert parsed and parsed[0].get_type() == "HEARTBEAT" and parsed[0].type == 6
    finally:
        task.cancel()
        await asyncio.gather(task, return_exceptions=True)
        os.close(master)
        os.close(slave)


async def test_missing_serial_device_is_a_clear_link_error():
    ep = _endpoint("serial:/dev/does-not-exist:57600", [])
    with pytest.raises(LinkError, match="/dev/does-not-exist"):
        await ep.open()


async def _udp_in_and_frames(got: list, n: int) -> tuple[MavlinkEndpoint, list[bytes]]:
    """An open udpin endpoint (system 1) and n GPS_RAW_INT frames to send it."""
    a = _endpoint("udpin:127.0.0.1:0", got, sysid=1)
    await a.open()
    codec = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    return a, [codec.gps_raw_int_encode(k, 3, 1, 2, 3, 4, 5, 6, 7, 8).pack(codec)
               for k in range(n)]  # fmt: skip


async def test_waiting_datagrams_are_read_in_one_wake_up_each_whole():
    got = []
    a, frames = await _udp_in_and_frames(got, 10)
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        for f in frames:  # all queued before the loop runs again
            s.sendto(f, ("127.0.0.1", a.local_port))
        await _until(lambda: len(got) == 10)
    try:
        assert len({t for _m, t in got}) == 1  # one wake-up of the loop took all ten
        assert [m.get_msgbuf() for m, _t in got] == frames  # raw, whole, in order
        assert a.stats.by_id_in == {mav.MAVLINK_MSG_ID_GPS_RAW_INT: 10}
        assert a.stats.by_type_in == {"GPS_RAW_INT": 10}
    finally:
        await a.close()


class _Watching(MavlinkEndpoint):
    """A subclass hooked on each datagram (as flyer.sim.signing.VehiclePort is)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.seen = []

    def _datagram_from(self, data, addr):
        self.seen.append((data, addr))
        super()._datagram_from(data, addr)


async def test_a_subclass_hook_sees_every_datagram_of_a_batch():
    got = []
    a = _Watching(parse_link_url("udpin:127.0.0.1:0"), source_system=255,
                  source_component=190, on_message=lambda m, t: got.append(m))  # fmt: skip
    await a.open()
    codec = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    frames = [codec.gps_raw_int_encode(k, 3, 1, 2, 3, 4, 5, 6, 7, 8).pack(codec) for k in range(5)]
    import socket

    try:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            for f in frames:
                s.sendto(f, ("127.0.0.1", a.local_port))
            await _until(lambda: len(got) == 5)
            assert [d for d, _addr in a.seen] == frames  # the hook, then the messages
            assert {addr[1] for _d, addr in a.seen} == {s.getsockname()[1]}  # the sender
    finally:
        await a.close()


class _Baseline(MavlinkEndpoint):
    FAST_CODEC = False  # pymavlink's pack and parse, asyncio's datagram transport


@pytest.mark.parametrize("cls", [MavlinkEndpoint, _Baseline])
async def test_the_setpoint_arrives_the_same_either_path(cls):
    got = []
    a = _endpoint("udpin:127.0.0.1:0", got, sysid=1)
    await a.open()
    b = cls(parse_link_url(f"udpout:127.0.0.1:{a.local_port}"), source_system=255,
            source_component=190, on_message=lambda m, t: None)  # fmt: skip
    await b.open()
    try:
        assert b.send_velocity_setpoint(1234, 1, 1, 8, 1479, 8.44, 8.46, -1.05, 0.472)
        assert b.send_velocity_setpoint(1235, 1, 1, 8, 1479, 0.0, 0.0, 0.0, 0.0)
        await _until(lambda: len(got) == 2)
        m = got[0][0]
        assert (m.get_type(), m.time_boot_ms, m.coordinate_frame, m.type_mask) == (
            "SET_POSITION_TARGET_LOCAL_NED", 1234, 8, 1479)
        assert (m.vx, m.vy, m.vz, m.yaw_rate) == pytest.approx((8.44, 8.46, -1.05, 0.472))
        assert [g.get_seq() for g, _t in got] == [0, 1] and b.mav.seq == 2
    finally:
        await a.close()
        await b.close()


async def test_an_owned_udp_link_never_wakes_the_loop_and_keeps_each_arrival_time():
    import socket
    import time

    got = []
    a, frames = await _udp_in_and_frames(got, 6)
    try:
        # the first socket to ask for stamps turns them on from a kernel work queue, a
        # moment later (a datagram before that is stamped at its read); the daemon's link
        # opens seconds before the tick takes it
        await asyncio.sleep(0.1)
        assert a.can_own_reads and a.own_reads(True)
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            sent_s = []
            for f in frames:
                sent_s.append(time.monotonic())
                s.sendto(f, ("127.0.0.1", a.local_port))
                await asyncio.sleep(0.02)  # the loop runs: it must not read them
            assert got == []
            drained_s = time.monotonic()
            assert a.drain() == 6
            assert a.drain() == 0  # nothing left
            assert [m.get_msgbuf() for m, _t in got] == frames  # whole, in order
            times = [t for _m, t in got]
            # each datagram's own arrival (the kernel's stamp), not the drain's clock read;
            # the stamp is CLOCK_REALTIME brought to monotonic by one offset, which a
            # slewing wall clock moves by tens of microseconds: 1 ms of slack before
            assert all(t0 - 1e-3 <= t <= drained_s for t0, t in zip(sent_s, times, strict=True))
            assert times == sorted(times) and times[-1] - times[0] >= 0.08
            assert a.own_reads(False) is False  # given back: the loop reads again
            s.sendto(frames[0], ("127.0.0.1", a.local_port))
            await _until(lambda: len(got) == 7)
            assert a.drain() == 0
    finally:
        await a.close()


async def test_a_link_on_asyncio_transports_cannot_be_owned():
    got = []
    a = _Baseline(parse_link_url("udpin:127.0.0.1:0"), source_system=1, source_component=1,
                  on_message=lambda m, t: got.append(m))  # fmt: skip
    await a.open()
    try:
        assert not a.can_own_reads
        assert a.own_reads(True) is False  # the loop goes on reading it
        assert a.drain() == 0
    finally:
        await a.close()


async def test_a_link_whose_kernel_does_not_stamp_arrivals_is_not_owned(monkeypatch):
    # there each datagram would take its owner's read time, up to a period late: the
    # loop goes on reading it as it arrives (a 32-bit or non-Linux system, say)
    from flyer.link import kernel_stamps

    monkeypatch.setattr(kernel_stamps, "SO_TIMESTAMPNS", None)
    got = []
    a = _endpoint("udpin:127.0.0.1:0", got, sysid=1)
    await a.open()
    codec = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    try:
        assert not a.can_own_reads
        assert a.own_reads(True) is False
        import socket

        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.sendto(codec.heartbeat_encode(2, 3, 0, 0, 0).pack(codec), ("127.0.0.1", a.local_port))
            await _until(lambda: len(got) == 1)  # read by the loop, no drain needed
    finally:
        await a.close()
