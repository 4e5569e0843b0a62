"""Codec throughput: messages/s through flyer's link layer against pymavlink's bare codec.

The same messages both ways, one per datagram as on UDP:
- encode: flyer = `MavlinkEndpoint.send_velocity_setpoint(...)` (flyer.link.fastpack,
  sequence, byte counters, the bytes-out hook, a no-op write), as the daemon sends at
  each tick; flyer_baseline = the link as it was, `send(msg)` of the dialect's
  `*_encode` (pymavlink's pack); bare = `*_encode` then `msg.pack(mav)`.
- decode: flyer = `MavlinkEndpoint._feed(datagram, addr)` (framing and CRC, the
  torn-frame check, counters per id, a handler that reads nothing: the messages flyer
  does not use); flyer_read = the same with a handler that reads every message (each
  decoded); flyer_baseline = the link as it was (parse_buffer); bare =
  `mav.parse_buffer(datagram)`.
Ratios are taken repetition by repetition.
"""

from __future__ import annotations

import time
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mav

from benchmarks.stats import runs
from flyer.link.mavlink import MavlinkEndpoint
from flyer.link.url import parse_link_url


def _telemetry(codec: mav.MAVLink, k: int) -> mav.MAVLink_message:
    """The vehicle's stream as flyer receives it: a mix of the telemetry it asks for."""
    kind = k % 6
    if kind == 0:
        return codec.attitude_encode(k, 0.1, 0.05, 1.2, 0.01, 0.02, 0.3)
    if kind == 1:
        return codec.local_position_ned_encode(k, 10.0, 20.0, -25.0, 8.4, 8.5, -1.0)
    if kind == 2:
        return codec.global_position_int_encode(k, 465191000, 65668000, 425000, 25000,
                                                840, 850, -100, 12000)  # fmt: skip
    if kind == 3:
        return codec.vfr_hud_encode(12.0, 12.0, 120, 50, 25.0, 1.0)
    if kind == 4:
        return codec.set_position_target_local_ned_encode(
            k, 255, 190, 8, 1479, 0, 0, 0, 8.44, 8.46, -1.05, 0, 0, 0, 0, 0.47)
    return codec.heartbeat_encode(2, 3, 217, 4, 4)


def _setpoint(codec: mav.MAVLink, k: int) -> mav.MAVLink_message:
    return codec.set_position_target_local_ned_encode(
        k, 1, 1, 8, 1479, 0.0, 0.0, 0.0, 8.44, 8.46, -1.05, 0.0, 0.0, 0.0, 0.0, 0.472
    )


class _BaselineEndpoint(MavlinkEndpoint):
    FAST_CODEC = False


def _read(msg: Any, _t: float) -> None:
    """Reads two fields of each message, as the vehicle session does (so each is decoded)."""
    names = mav.mavlink_map[msg.get_msgId()].fieldnames
    getattr(msg, names[0])
    getattr(msg, names[-1])


def _endpoint(baseline: bool = False, on_message: Any = None) -> MavlinkEndpoint:
    cls = _BaselineEndpoint if baseline else MavlinkEndpoint
    ep = cls(parse_link_url("udpout:127.0.0.1:9"), source_system=255, source_component=190,
             on_message=on_message or (lambda _m, _t: None), on_bytes_out=lambda _d, _t: None,
             name="bench")  # fmt: skip
    ep._set_writer(lambda _d: None)  # no socket: the layer's own cost only
    return ep


def _rate(n: int, seconds: float) -> float:
    return n / seconds if seconds > 0 else float("nan")


def one_round(n: int) -> dict[str, float]:
    vehicle = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    datagrams = [_telemetry(vehicle, k).pack(vehicle) for k in range(n)]
    addr = ("127.0.0.1", 14550)

    ep = _endpoint()
    t0 = time.perf_counter()
    for k in range(n):
        ep.send_velocity_setpoint(k, 1, 1, 8, 1479, 8.44, 8.46, -1.05, 0.472)
    flyer_enc = time.perf_counter() - t0

    ep = _endpoint(baseline=True)
    t0 = time.perf_counter()
    for k in range(n):
        ep.send(_setpoint(ep.mav, k))
    base_enc = time.perf_counter() - t0

    bare = mav.MAVLink(None, srcSystem=255, srcComponent=190)
    t0 = time.perf_counter()
    for k in range(n):
        _setpoint(bare, k).pack(bare)
    bare_enc = time.perf_counter() - t0

    decode: dict[str, float] = {}
    for name, baseline, handler in (("flyer", False, None), ("flyer_read", False, _read),
                                    ("flyer_baseline", True, None)):  # fmt: skip
        ep = _endpoint(baseline, handler)
        t0 = time.perf_counter()
        for d in datagrams:
            ep._feed(d, addr)
        decode[name] = _rate(n, time.perf_counter() - t0)
        if ep.stats.packets_in != n:
            raise RuntimeError(f"{name} decoded {ep.stats.packets_in} of {n} messages")

    bare = mav.MAVLink(None)
    bare.robust_parsing = True
    t0 = time.perf_counter()
    got = 0
    for d in datagrams:
        got += len(bare.parse_buffer(d) or [])
    bare_dec = time.perf_counter() - t0
    if got != n:
        raise RuntimeError(f"pymavlink decoded {got} of {n} messages")
    return {
        "encode_flyer": _rate(n, flyer_enc), "encode_flyer_baseline": _rate(n, base_enc),
        "encode_bare": _rate(n, bare_enc), "decode_flyer": decode["flyer"],
        "decode_flyer_read": decode["flyer_read"],
        "decode_flyer_baseline": decode["flyer_baseline"], "decode_bare": _rate(n, bare_dec),
    }  # fmt: skip


def measure(rounds: int, n: int) -> dict[str, Any]:
    one_round(min(n, 200))  # warm up
    rs = [one_round(n) for _ in range(rounds)]
    return {
        "figures": {
            "codec_encode_flyer_msgs_per_s": runs([r["encode_flyer"] for r in rs], 0),
            "codec_encode_pymavlink_msgs_per_s": runs([r["encode_bare"] for r in rs], 0),
            "codec_decode_flyer_msgs_per_s": runs([r["decode_flyer"] for r in rs], 0),
            "codec_decode_pymavlink_msgs_per_s": runs([r["decode_bare"] for r in rs], 0),
            "codec_encode_flyer_baseline_msgs_per_s": runs(
                [r["encode_flyer_baseline"] for r in rs], 0),
            "codec_decode_flyer_read_msgs_per_s": runs([r["decode_flyer_read"] for r in rs], 0),
            "codec_decode_flyer_baseline_msgs_per_s": runs(
                [r["decode_flyer_baseline"] for r in rs], 0),
            "ratio_codec_decode_flyer_read_over_pymavlink": runs(
                [r["decode_flyer_read"] / r["decode_bare"] for r in rs], 3),
            "ratio_codec_encode_flyer_over_pymavlink": runs(
                [r["encode_flyer"] / r["encode_bare"] for r in rs], 3),
            "ratio_codec_decode_flyer_over_pymavlink": runs(
                [r["decode_flyer"] / r["decode_bare"] for r in rs], 3),
        },
        "messages_per_round": n,
    }
