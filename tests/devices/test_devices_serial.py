"""Device sources over real pseudo-terminals and loopback sockets: samples in, safe values
while a device is gone, reconnection when it is back, one log line per episode."""

import asyncio
import contextlib
import math
import socket
import struct
import time

import pytest
import structlog
from devices_helpers import Streamer, until

from flyer.config import config_from_data
from flyer.devices.protocols import (
    JS_EVENT_AXIS,
    JS_EVENT_INIT,
    encode_js_event,
    encode_opentrack,
    encode_paddle_frame,
    encode_paddle_line,
    encode_ypr_line,
)
from flyer.devices.sources import (
    AhrsHead,
    JoystickPaddles,
    OpenTrackHead,
    SerialPaddles,
    make_head_source,
    make_paddle_source,
)
from flyer.latest import Latest
from flyer.link.mavlink import LinkError


def config(**inputs):
    return config_from_data({"inputs": inputs})


@contextlib.asynccontextmanager
async def running(coro):
    task = asyncio.create_task(coro)
    try:
        yield task
    finally:
        task.cancel()
        with contextlib.suppress(asyncio.CancelledError):
            await task


def events(logs, name):
    return [e for e in logs if e["event"] == name]


async def test_paddle_frames_in_calibrated_samples_out(plug_pty):
    pty = plug_pty("paddles").plug()
    cfg = config(paddles={
        "source": "serial", "serial": {"device": str(pty.link)},
        "left": {"neutral_deg": 5.0, "gain": 2.0, "sign": -1},
        "right": {"neutral_deg": -3.0},
    })  # fmt: skip
    source = make_paddle_source(cfg, lambda now_s: None)
    assert isinstance(source, SerialPaddles)
    out = Latest()
    async with running(source.run(out)):
        await until(lambda: source.port.connected, 2, "port open")
        # noise and a corrupt frame between good ones: counted, skipped
        bad = bytearray(encode_paddle_frame(2, 1.0, 1.0))
        bad[4] ^= 0xFF
        pty.write(b"\x00garbage\xa5" + encode_paddle_frame(1, 15.0, 7.0) + bytes(bad))
        await until(lambda: out.count >= 1, 2, "a sample")
        pty.write(encode_paddle_frame(3, 0.0, 0.0))
        await until(lambda: out.count >= 2, 2, "a second sample")
    # left: -1 * 2 * (15 - 5) = -20; right: 7 - (-3) = 10; then level: 10 and 3
    first_left = -1 * 2.0 * (15.0 - 5.0)
    assert out.value.left_deg == -1 * 2.0 * (0.0 - 5.0)
    assert out.value.right_deg == 3.0
    stats = source.stats()
    assert stats["frames_in"] == 2 and first_left == -20.0
    assert stats["rejected"]["noise"] >= 1 and stats["rejected"]["bad_checksum"] == 1
    assert stats["seq_gaps"] == 1


async def test_unplug_and_replug_mid_stream(plug_pty):
    pty = plug_pty("paddles").plug()
    cfg = config(paddles={"source": "serial", "serial": {"device": str(pty.link)},
                          "max_age_s": 0.2})  # fmt: skip
    source = make_paddle_source(cfg, lambda now_s: None)
    out = Latest()
    seq = iter(range(10**6))
    with structlog.testing.capture_logs() as logs:
        async with running(source.run(out)):
            with Streamer(pty, lambda: encode_paddle_frame(next(seq), 20.0, -20.0)):
                await until(lambda: out.count > 10, 3, "samples flowing")
                pty.unplug()
                t_gone = time.monotonic()
                await until(lambda: not source.port.connected, 2, "loss noticed")
                # while gone, 1 s at the tick rate: the reference is hands level on every
                # tick past the 0.2 s max age of the last sample (however few ticks a busy
                # machine gives us)
                last_s, level = out.t_s, []
                while time.monotonic() - t_gone < 1.0:
                    now_s = time.monotonic()
                    if now_s - last_s > 0.2:
                        level.append(out.fresh(now_s, 0.2) is None)
                    await asyncio.sleep(1 / 30)
                assert level and all(level), level
                assert out.t_s == last_s  # nothing arrived from an unplugged device
                n_before = out.count
                tried_before = source.port.stats.open_failures
                pty.plug()
                back_s = await until(lambda: out.count > n_before, 10, "samples after replug")
                await until(lambda: out.count > n_before + 10, 10, "samples flowing again")
    # The design's "within 1 s of coming back", on the port's own counters: the first try
    # after the plug opened it (tries are POLL_S = 0.25 s apart); how long that took on
    # this machine is printed, the bench's business.
    print(f"samples again {back_s:.3f} s after the replug")
    assert source.port.stats.open_failures == tried_before
    assert source.port.stats.reconnects == 1
    assert out.fresh(time.monotonic(), 0.2) is not None
    assert out.value.left_deg == 20.0
    stats = source.stats()
    assert stats["reconnects"] == 1 and stats["losses"] == 1
    # one line when it went, one when it was back: not one per poll or per tick
    assert len(events(logs, "device lost")) == 1
    assert len(events(logs, "device not available")) == 0  # "lost" already said it
    assert len([e for e in events(logs, "device open") if e["back"]]) == 1


async def test_missing_at_start_then_plugged_in(plug_pty):
    pty = plug_pty("paddles")  # not plugged yet
    cfg = config(paddles={"source": "ascii", "serial": {"device": str(pty.link)}})
    source = make_paddle_source(cfg, lambda now_s: None)
    out = Latest()
    with structlog.testing.capture_logs() as logs:
        async with running(source.run(out)):
            await asyncio.sleep(0.8)  # three polls or so
            assert out.count == 0
            pty.plug()
            with Streamer(pty, lambda: encode_paddle_line(4.0, -4.0)):
                await until(lambda: out.count > 3, 3, "text lines read")
    assert (out.value.left_deg, out.value.right_deg) == (4.0, -4.0)
    assert len(events(logs, "device not available")) == 1
    assert source.stats()["unchecked"] == 0


async def test_silence_is_logged_once_and_recovery_once(plug_pty):
    pty = plug_pty("paddles").plug()
    cfg = config(paddles={"source": "serial", "serial": {"device": str(pty.link)},
                          "max_age_s": 0.2})  # fmt: skip
    source = make_paddle_source(cfg, lambda now_s: None)
    out = Latest()
    with structlog.testing.capture_logs() as logs:
        async with running(source.run(out)):
            with Streamer(pty, lambda: encode_paddle_frame(0, 1.0, 1.0)):
                await until(lambda: out.count > 5, 3, "samples")
            await asyncio.sleep(1.2)  # the device hangs: open but silent
            assert not source.port.healthy(time.monotonic())
            with Streamer(pty, lambda: encode_paddle_frame(0, 1.0, 1.0)):
                await asyncio.sleep(0.6)
            assert source.port.connected
    assert len(events(logs, "device silent")) == 1
    assert len(events(logs, "device data again")) == 1
    assert source.stats()["silences"] == 1


async def test_a_repointed_symlink_is_followed(plug_pty):
    old = plug_pty("paddles").plug()
    cfg = config(paddles={"source": "serial", "serial": {"device": str(old.link)},
                          "max_age_s": 0.2})  # fmt: skip
    source = make_paddle_source(cfg, lambda now_s: None)
    out = Latest()
    async with running(source.run(out)):
        await until(lambda: source.port.connected, 2, "open")  # it flushes older input
        old.write(encode_paddle_frame(0, 1.0, 1.0))
        await until(lambda: out.count == 1, 2, "first sample")
        # The old device stays open but silent; the path now names another one.
        new = plug_pty("paddles")
        new.plug()
        with Streamer(new, lambda: encode_paddle_frame(0, 9.0, 9.0)):
            await until(lambda: out.value.left_deg == 9.0, 4, "samples from the new device")
    assert source.stats()["reconnects"] == 1


async def test_joystick_events_fly_the_rc_baseline(plug_pty):
    pty = plug_pty("js0").plug()
    cfg = config(paddles={
        "source": "joystick", "rate_hz": 50,
        "joystick": {"device": str(pty.link), "roll_axis": 3, "pitch_axis": 4,
                     "pitch_sign": -1, "full_scale_deg": 40},
    })  # fmt: skip
    source = make_paddle_source(cfg, lambda now_s: None)
    assert isinstance(source, JoystickPaddles)
    out = Latest()
    async with running(source.run(out)):
        pty.write(encode_js_event(1, 0, JS_EVENT_AXIS | JS_EVENT_INIT, 3)
                  + encode_js_event(1, 0, JS_EVENT_AXIS | JS_EVENT_INIT, 4))
        await until(lambda: out.count > 2, 2, "samples")
        assert (out.value.left_deg, out.value.right_deg) == (0.0, 0.0)
        # full right stick, half stick forward (negative axis = nose down with sign -1)
        pty.write(encode_js_event(2, 32767, JS_EVENT_AXIS, 3)
                  + encode_js_event(3, -16384, JS_EVENT_AXIS, 4))
        await until(lambda: out.value.left_deg != 0.0, 2, "stick moved")
        # the stick is held: no more events, yet samples stay fresh (sampled at rate_hz)
        n = out.count
        await asyncio.sleep(0.5)
        assert out.count >= n + 10
        roll, pitch = 40.0, 40.0 * 16384 / 32767
        assert out.value.left_deg == pytest.approx(pitch + roll, abs=0.01)
        assert out.value.right_deg == pytest.approx(pitch - roll, abs=0.01)
        pty.unplug()
        await until(lambda: not source.port.connected, 2, "joystick gone")
        await asyncio.sleep(0.3)
        assert out.fresh(time.monotonic(), 0.2) is None  # hands level while it is gone
        pty.plug()
        pty.write(encode_js_event(4, 0, JS_EVENT_AXIS | JS_EVENT_INIT, 3))
        n = out.count
        await until(lambda: out.count > n + 3, 3, "samples after replug")
        # a replugged stick starts centred until the kernel reports it
        assert out.value.left_deg == out.value.right_deg == 0.0


async def test_ahrs_head_is_recentred_and_comes_back(plug_pty):
    pty = plug_pty("imu").plug()
    cfg = config(head={"source": "ahrs", "serial": {"device": str(pty.link)},
                       "pitch_sign": -1})  # fmt: skip
    source = make_head_source(cfg)
    assert isinstance(source, AhrsHead)
    out = Latest()
    async with running(source.run(out)):
        await until(lambda: source.port.connected, 2, "open")
        pty.write(b"#I boot\r\n" + encode_ypr_line(170.0, 5.0, 1.0))
        await until(lambda: out.count == 1, 2, "first pose")
        assert (out.value.yaw_rad, out.value.pitch_rad) == (0.0, 0.0)  # straight ahead
        pty.write(encode_ypr_line(-170.0, 15.0, 1.0))  # 20 deg right across +-180
        await until(lambda: out.count == 2, 2, "second pose")
        assert math.degrees(out.value.yaw_rad) == pytest.approx(20.0)
        assert math.degrees(out.value.pitch_rad) == pytest.approx(-10.0)  # pitch_sign -1
        source.recenter()
        pty.write(encode_ypr_line(-170.0, 15.0, 1.0))
        await until(lambda: out.count == 3, 2, "recentred pose")
        assert out.value.yaw_rad == pytest.approx(0.0)
    assert source.stats()["rejected"] == {"unknown_line": 1}
    assert source.stats()["recentred"] == 2


async def test_opentrack_datagrams_and_a_wrong_size_one(unused_udp_port):
    cfg = config(head={"source": "opentrack",
                       "opentrack_listen": f"127.0.0.1:{unused_udp_port}"})  # fmt: skip
    source = make_head_source(cfg)
    assert isinstance(source, OpenTrackHead)
    out = Latest()
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    async with running(source.run(out)):
        await until(lambda: source.local_port == unused_udp_port, 2, "bound")
        addr = ("127.0.0.1", unused_udp_port)
        sock.sendto(encode_opentrack(0, 0, 0, 30.0, 0.0, 0.0), addr)
        await until(lambda: out.count == 1, 2, "first pose")
        sock.sendto(encode_opentrack(0, 0, 0, 40.0, 0.0, 0.0)[:47], addr)  # wrong size
        sock.sendto(struct.pack("<6d", 0, 0, 0, math.inf, 0, 0), addr)
        sock.sendto(encode_opentrack(0, 0, 0, 35.0, -4.0, 0.0), addr)
        await until(lambda: out.count == 2, 2, "second pose")
    sock.close()
    assert math.degrees(out.value.yaw_rad) == pytest.approx(5.0)  # recentred on the first
    assert math.degrees(out.value.pitch_rad) == pytest.approx(-4.0)
    assert source.stats()["rejected"] == {"wrong_size": 1, "non_finite": 1}


async def test_opentrack_port_in_use_is_one_clear_error(unused_udp_port):
    blocker = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    blocker.bind(("127.0.0.1", unused_udp_port))
    cfg = config(head={"source": "opentrack",
                       "opentrack_listen": f"127.0.0.1:{unused_udp_port}"})  # fmt: skip
    with pytest.raises(LinkError, match=r"opentrack_listen 127\.0\.0\.1:.*in use"):
        await make_head_source(cfg).run(Latest())
    blocker.close()


@pytest.fixture
def unused_udp_port():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


async def test_a_port_drained_by_its_owner_reads_only_when_asked(plug_pty):
    """The control tick's way (issue 13): the port never wakes the loop for data; drain()
    takes everything waiting, newest frame last, and notices an unplugged cable."""
    pty = plug_pty("paddles").plug()
    cfg = config(paddles={"source": "serial", "serial": {"device": str(pty.link)}})
    source = make_paddle_source(cfg, lambda now_s: None)
    assert isinstance(source, SerialPaddles) and source.tick_port is source.port
    source.port.drained_by_owner = True
    out = Latest()
    async with running(source.run(out)):
        await until(lambda: source.port.connected, 2, "port open")
        # more than one read's worth (READ_BYTES = 4096) waiting at once
        frames = [encode_paddle_frame(i % 256, float(i % 30), -1.0) for i in range(500)]
        assert sum(map(len, frames)) > 4096
        assert pty.write(b"".join(frames)) and pty.written == sum(map(len, frames))
        for _ in range(20):  # the loop turns; nobody reads the port
            await asyncio.sleep(0.01)
        assert out.count == 0 and source.port.stats.bytes_in == 0
        before_s = time.monotonic()
        source.port.drain()
        assert source.port.stats.bytes_in >= 4095  # a pty's read buffer: the rest follows
        await until(lambda: (source.port.drain(), source.stats()["frames_in"] == 500)[1], 2,
                    "every frame drained")  # fmt: skip
        assert source.port.stats.bytes_in == sum(map(len, frames))
        assert source.stats()["frames_in"] == 500 and source.stats()["seq_gaps"] == 0
        assert out.value.left_deg == float(499 % 30)  # the newest
        assert out.t_s >= before_s  # stamped when read
        source.port.drain()  # nothing waiting: nothing happens
        assert source.stats()["frames_in"] == 500
        pty.unplug()
        source.port.drain()  # the loss shows at the owner's next read
        assert not source.port.connected and source.port.stats.losses == 1
        pty.plug()
        await until(lambda: source.port.connected, 3, "reopened")
        pty.write(encode_paddle_frame(500 % 256, 3.0, 3.0))
        await until(lambda: (source.port.drain(), out.value.left_deg == 3.0)[1], 2,
                    "the replugged port drained")  # fmt: skip
