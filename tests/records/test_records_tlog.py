"""The tlog and events formats, and the flight folder writer, without a flight."""

import json
import math
import struct
import threading
import time
from datetime import UTC, datetime
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mav

from flyer.config import config_from_data, load_config
from flyer.messages import PaddleSample, VelocityCommand
from flyer.records.events import EventsDecoder, encode_event, read_events
from flyer.records.tlog import (
    LINK_SENT,
    LINK_VEHICLE,
    TlogCounters,
    TlogDecoder,
    decode_packet,
    encode_record,
    read_tlog,
)
from flyer.records.writer import FlightRecorder, flight_folder_name

T0 = 1_797_000_000.0  # a UNIX time in 2026


def _packets(n: int, sysid: int = 1) -> list[bytes]:
    m = mav.MAVLink(None, srcSystem=sysid, srcComponent=1)
    out = []
    for i in range(n):
        msg = (
            m.heartbeat_encode(mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_ARDUPILOTMEGA, 1, 4, 4)
            if i % 3 == 0
            else m.attitude_encode(i * 10, 0.1 * i, -0.05, 1.0, 0.0, 0.0, 0.2)
        )
        out.append(bytes(msg.pack(m)))
        m.seq = (m.seq + 1) % 256
    return out


def _tlog_bytes(n: int) -> tuple[bytes, list[float]]:
    times = [T0 + 0.01 * i for i in range(n)]
    data = b"".join(
        encode_record(t, p, LINK_SENT if i % 5 == 0 else LINK_VEHICLE)
        for i, (t, p) in enumerate(zip(times, _packets(n), strict=True))
    )
    return data, times


# ------------------------------------------------------------------------- tlog


def test_record_is_a_big_endian_microsecond_stamp_then_the_packet():
    packet = _packets(1)[0]
    rec = encode_record(T0 + 0.123456, packet, LINK_SENT)
    (usec,) = struct.unpack(">Q", rec[:8])
    assert usec & 3 == 3  # MAVProxy's link number 3: sent by the ground station
    assert abs(usec * 1e-6 - (T0 + 0.123456)) < 5e-6
    assert rec[8:] == packet


def test_pymavlink_reads_what_we_write_with_every_timestamp(tmp_path):
    data, times = _tlog_bytes(300)
    path = tmp_path / "f.tlog"
    path.write_bytes(data)
    conn = mavutil.mavlink_connection(str(path))
    got = []
    while (msg := conn.recv_match()) is not None:
        got.append((msg._timestamp, msg.get_type(), msg._link))
    conn.close()
    assert len(got) == 300
    assert all(abs(t - want) < 5e-6 for (t, _, _), want in zip(got, times, strict=True))
    assert [k for _, k, _ in got][:3] == ["HEARTBEAT", "ATTITUDE", "ATTITUDE"]
    assert {link for _, _, link in got} == {LINK_VEHICLE, LINK_SENT}
    ours = [(t, m.get_type(), m._link) for t, m in read_tlog(path)]
    assert [(round(t, 5), k, ln) for t, k, ln in ours] == [
        (round(t, 5), k, ln) for t, k, ln in got
    ]


def test_mavexplorers_reader_takes_it_too(tmp_path):
    # MAVExplorer opens tlogs with mavutil.mavmmaplog (memory-mapped, indexed by type).
    data, _ = _tlog_bytes(120)
    path = tmp_path / "f.tlog"
    path.write_bytes(data)
    log = mavutil.mavmmaplog(str(path))
    n = 0
    while log.recv_msg() is not None:
        n += 1
    log.close()
    assert n == 120


def test_truncated_last_record_ends_the_file_quietly(tmp_path):
    data, _ = _tlog_bytes(50)
    for cut in (1, 5, 8, 9, 20):
        path = tmp_path / f"cut{cut}.tlog"
        path.write_bytes(data[:-cut])
        counters = TlogCounters()
        got = list(read_tlog(path, counters=counters))
        assert len(got) == 49, cut
        assert counters.truncated_bytes > 0 and counters.bad_packets == 0


def test_garbage_in_the_middle_is_skipped_and_counted(tmp_path):
    records = [encode_record(T0 + i, p) for i, p in enumerate(_packets(40))]
    # 70 bytes whose would-be stamps are centuries away from the flight's: not records
    junk = b"\x00garbage\xfe\x01" * 7
    path = tmp_path / "g.tlog"
    path.write_bytes(b"".join(records[:20]) + junk + b"".join(records[20:]))
    counters = TlogCounters()
    got = list(read_tlog(path, counters=counters))
    assert [round(t - T0) for t, _ in got] == list(range(40))
    assert counters.skipped_bytes == len(junk) and counters.bad_packets == 0


def test_a_bad_crc_is_counted_not_raised(tmp_path):
    recs = [bytearray(encode_record(T0 + i, p)) for i, p in enumerate(_packets(10))]
    recs[4][-1] ^= 0xFF  # flip the CRC's high byte
    path = tmp_path / "crc.tlog"
    path.write_bytes(b"".join(recs))
    counters = TlogCounters()
    assert len(list(read_tlog(path, counters=counters))) == 9
    assert counters.bad_packets == 1


def test_types_filter_decodes_only_those(tmp_path):
    data, _ = _tlog_bytes(30)
    path = tmp_path / "t.tlog"
    path.write_bytes(data)
    kinds = {m.get_type() for _, m in read_tlog(path, types={"HEARTBEAT"})}
    assert kinds == {"HEARTBEAT"}


@settings(max_examples=60, deadline=None)
@given(st.lists(st.integers(1, 200), min_size=1, max_size=30))
def test_any_split_of_the_stream_gives_the_same_records(cuts):
    data, times = _tlog_bytes(25)
    dec = TlogDecoder()
    got, pos = [], 0
    for c in cuts:
        got += dec.feed(data[pos : pos + c])
        pos += c
    got += dec.feed(data[pos:])
    assert [round(r.t_unix_s, 5) for r in got] == [round(t, 5) for t in times]
    assert dec.finish() == 0


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=600))
def test_hostile_bytes_never_raise(junk):
    data, _ = _tlog_bytes(5)
    dec = TlogDecoder()
    records = dec.feed(junk + data) + dec.feed(junk)
    dec.finish()
    m = mav.MAVLink(None)
    decoded = [decode_packet(m, r) for r in records]  # a message, or None: never raises
    assert all(x is None or isinstance(x, mav.MAVLink_message) for x in decoded)
    assert sum(x is not None for x in decoded) <= len(records)


# ----------------------------------------------------------------------- events


def test_event_lines_are_json_with_t_and_kind_first_and_no_nan():
    line = encode_event(T0, "command", {"vx_mps": 1.5, "yaw_rate_rps": math.nan, "t": 5})
    assert line.endswith(b"\n")
    obj = json.loads(line)
    assert list(obj)[:2] == ["t", "kind"]
    assert obj == {"t": T0, "kind": "command", "vx_mps": 1.5, "yaw_rate_rps": None}


def test_torn_last_line_and_junk_lines_are_skipped_and_counted(tmp_path):
    lines = [encode_event(T0 + i, "phase", {"phase": "steer"}) for i in range(5)]
    path = tmp_path / "e.jsonl"
    path.write_bytes(b"".join(lines[:3]) + b"not json\n[1,2]\n{\"kind\":\"x\"}\n" + lines[3]
                     + lines[4][:-7])  # fmt: skip
    dec_counters = EventsDecoder().counters
    got = list(read_events(path, counters=dec_counters))
    assert [e["t"] for e in got] == [T0, T0 + 1, T0 + 2, T0 + 3]
    assert dec_counters.bad_lines == 3
    assert dec_counters.truncated_bytes > 0


@settings(max_examples=100, deadline=None)
@given(st.binary(max_size=400))
def test_events_decoder_takes_any_bytes(junk):
    dec = EventsDecoder()
    out = dec.feed(junk + b"\n" + encode_event(T0, "k") + junk)
    dec.finish()
    assert any(e["kind"] == "k" for e in out)


# ----------------------------------------------------------------------- writer


def _cfg(tmp_path: Path):
    data = {"records": {"root": str(tmp_path / "flights")}, "gcs": "udpout:127.0.0.1:14550"}
    return config_from_data(data)


def test_folder_named_by_utc_start_time_and_never_shared(tmp_path):
    t = datetime(2026, 12, 13, 5, 12, 0, 400_000, tzinfo=UTC).timestamp()
    assert flight_folder_name(t) == "2026-12-13T05-12-00Z"
    cfg = _cfg(tmp_path)
    a, b = FlightRecorder(cfg), FlightRecorder(cfg)
    b.started_unix_s = a.started_unix_s  # the same second
    fa, fb = a.open(), b.open()
    try:
        assert fa != fb and fa.parent == fb.parent == tmp_path / "flights"
        assert fb.name.startswith(fa.name)
    finally:
        a.close({})
        b.close({})


def test_config_yaml_reloads_to_the_same_config(tmp_path):
    cfg = _cfg(tmp_path)
    rec = FlightRecorder(cfg)
    folder = rec.open()
    rec.close({"ok": 1})
    assert load_config(folder / "config.yaml") == cfg
    assert json.loads((folder / "summary.json").read_text())["ok"] == 1


def test_data_reaches_the_os_within_half_a_second_without_closing(tmp_path):
    rec = FlightRecorder(_cfg(tmp_path))
    folder = rec.open()
    try:
        now = time.monotonic()
        for p in _packets(30):
            rec.packet_out(p, now)
        rec.event("command", VelocityCommand(1.0, 2.0, 0.5, 0.1, now), phase="steer")
        deadline = time.monotonic() + 3.0  # 0.25 s by design; loose on a shared machine
        while time.monotonic() < deadline:
            events = list(read_events(folder / "events.jsonl", kinds={"command"}))
            if events and len(list(read_tlog(folder / "flight.tlog"))) == 30:
                break
            time.sleep(0.05)
        else:
            raise AssertionError("nothing flushed")
        assert events[0]["vx_mps"] == 1.0 and events[0]["phase"] == "steer"
        assert abs(events[0]["t"] - rec.unix_s(now)) < 1e-5
        assert "t_s" not in events[0]  # the line's t is the message's own time
    finally:
        rec.close()
    assert not (folder / "summary.json").exists()  # no summary: not a clean exit


def test_high_rate_kinds_are_thinned_to_10_hz(tmp_path):
    rec = FlightRecorder(_cfg(tmp_path))
    folder = rec.open()
    t0 = time.monotonic()
    for i in range(90):  # 3 s of 30 Hz ticks
        rec.event("input", PaddleSample(1.0, -1.0, t0 + i / 30))
        rec.event("command", VelocityCommand(0, 0, 0, 0, t0 + i / 30))
    rec.close({})
    inputs = list(read_events(folder / "events.jsonl", kinds={"input"}))
    commands = list(read_events(folder / "events.jsonl", kinds={"command"}))
    assert 29 <= len(inputs) <= 31 and len(commands) == 90
    assert rec.stats.decimated_events == 90 - len(inputs)


def _pymavlink_times(path: Path) -> list[tuple[float, str, int]]:
    conn = mavutil.mavlink_connection(str(path))
    got = []
    while (msg := conn.recv_match()) is not None:
        got.append((msg._timestamp, msg.get_type(), msg._link))
    conn.close()
    return got


def test_packets_read_late_are_written_in_time_order(tmp_path):
    # The tick reads the link once a period: a packet stamped with its arrival is
    # appended after setpoints flyer sent later. The tlog must still go forward in time.
    rec = FlightRecorder(_cfg(tmp_path), flush_interval_s=3600.0)  # drained by hand
    folder = rec.open()
    hb, att = _packets(2)
    incoming = mav.MAVLink(None).decode(bytearray(att))
    now = time.monotonic()
    rec.packet_out(hb, now - 5.00)  # a heartbeat flyer sent
    rec.packet_in(incoming, now - 5.02)  # had arrived before it, read at the next tick
    rec.packet_out(hb, now - 4.99)
    rec._drain()  # the writer thread's step
    got = _pymavlink_times(folder / "flight.tlog")
    assert [(k, ln) for _, k, ln in got] == [
        ("ATTITUDE", LINK_VEHICLE), ("HEARTBEAT", LINK_SENT), ("HEARTBEAT", LINK_SENT),
    ]  # fmt: skip
    assert [round(t - rec.unix_s(now), 3) for t, _, _ in got] == [-5.02, -5.0, -4.99]
    assert rec.stats.stamps_raised == 0

    # newer than the holdback: held, then written at the close (stamped ahead, so that
    # no pause of this test can age it past the holdback)
    rec.packet_out(hb, now + 60.0)
    rec._drain()
    assert len(list(read_tlog(folder / "flight.tlog"))) == 3
    # older than what is on disk (read later than the holdback): the last time, counted
    rec.packet_in(incoming, now - 6.0)
    rec.close({})
    got = _pymavlink_times(folder / "flight.tlog")
    times = [t for t, _, _ in got]
    assert times == sorted(times) and len(got) == 5
    assert got[3][1:] == ("ATTITUDE", LINK_VEHICLE)  # its link number kept
    assert 0 < got[3][0] - got[2][0] < 5e-6 and rec.stats.stamps_raised == 1
    assert abs(got[4][0] - rec.unix_s(now + 60.0)) < 5e-6


class _StalledFile:
    """A file whose writes block until released: a disk that stopped answering."""

    def __init__(self) -> None:
        self.release = threading.Event()
        self.data = bytearray()

    def write(self, data: bytes) -> None:
        self.release.wait(5)
        self.data += data

    def flush(self) -> None:
        pass

    def close(self) -> None:
        pass


def test_a_stalled_disk_costs_counted_drops_not_memory_or_time(tmp_path):
    rec = FlightRecorder(_cfg(tmp_path), max_pending_bytes=20_000)
    rec.open()
    stalled = _StalledFile()
    real, rec._tlog = rec._tlog, stalled
    real.close()
    packet = _packets(1)[0]
    t_start = time.perf_counter()
    for _ in range(5000):
        rec.packet_out(packet, time.monotonic())
        if rec.stats.dropped_packets > 100:
            break
        time.sleep(0.0005)
    append_s = time.perf_counter() - t_start
    assert rec.stats.dropped_packets > 100
    assert rec._pending_bytes <= 20_000
    assert append_s < 10  # appending never waited on the stalled write (5 s each)
    stalled.release.set()
    rec.close({})


@pytest.mark.parametrize("bad_root", ["file", "nodir"])
def test_a_root_that_cannot_hold_folders_is_an_oserror(tmp_path, bad_root):
    blocker = tmp_path / "x"
    blocker.write_text("")
    root = blocker if bad_root == "file" else blocker / "sub"
    cfg = config_from_data({"records": {"root": str(root)}})
    with pytest.raises(OSError):
        FlightRecorder(cfg).open()
