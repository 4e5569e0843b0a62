"""`flyer echo --listen HOST:PORT`: the far end of `flyer latency-test --link udp:HOST:PORT`.

Run on the machine at the other side of a WiFi or IP radio link (the paper's Xbee
WiFi). A latency-test command that asks for feedback (the paper's protocol, its
default) gets it: feedback frames of the asked size at the command rate, each carrying
the newest command seen (flyer.latency.farend), from a clock of its own. Anything else
is sent back as it came. It answers anyone who can reach the port, so listen on the
link's own address, not 0.0.0.0, and stop it when the test is done.
"""

from __future__ import annotations

import argparse
import asyncio
import sys
from typing import Any

EXIT_OK, EXIT_USAGE = 0, 2
MAX_PEERS = 1024  # distinct senders remembered for the closing line
MAX_FEEDBACK_PEERS = 64  # senders with a feedback clock running at once


def parse_host_port(text: str) -> tuple[str, int]:
    """'HOST:PORT' (IPv6 as [::1]:PORT); ValueError with a one-line reason."""
    host, sep, port_text = text.strip().rpartition(":")
    host = host.strip("[]")
    if not sep or not host:
        raise ValueError(f"must be HOST:PORT, got {text!r}")
    try:
        port = int(port_text)
    except ValueError:
        raise ValueError(f"port must be an integer, got {port_text!r} in {text!r}") from None
    if not 0 <= port <= 65535:
        raise ValueError(f"port must be 0..65535, got {port} in {text!r}")
    return host, port


class _Echo(asyncio.DatagramProtocol):
    def __init__(self) -> None:
        from flyer.latency.farend import FeedbackFarEnd

        self._far_end = FeedbackFarEnd
        self.transport: asyncio.DatagramTransport | None = None
        self.echoed = 0
        self.feedback = 0
        self.errors = 0
        self.peers: set[Any] = set()
        self._far: dict[Any, Any] = {}  # peer -> its FeedbackFarEnd
        # peer -> (due time s, handle): uvloop's call_at returns a Handle without when()
        self._timers: dict[Any, tuple[float, asyncio.Handle]] = {}

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self.transport = transport  # type: ignore[assignment]

    def _send(self, data: bytes, addr: Any) -> bool:
        if self.transport is None:
            return False
        try:
            self.transport.sendto(data, addr)
        except OSError:
            self.errors += 1
            return False
        return True

    def datagram_received(self, data: bytes, addr: Any) -> None:
        if self.transport is None:
            return
        far = self._far.get(addr)
        if far is None:
            if len(self._far) >= MAX_FEEDBACK_PEERS:  # forget the longest-known peer
                old = next(iter(self._far))
                del self._far[old]
                timer = self._timers.pop(old, None)
                if timer is not None:
                    timer[1].cancel()
            far = self._far[addr] = self._far_end()
        now_s = asyncio.get_running_loop().time()
        for reply in far.on_frame(data, now_s):
            if self._send(reply, addr):
                self.echoed += 1
        if len(self.peers) < MAX_PEERS:
            self.peers.add(addr)
        self._schedule(addr)

    def _schedule(self, addr: Any) -> None:
        far = self._far.get(addr)
        if far is None:
            return
        due_s = far.next_tick_s()
        timer = self._timers.get(addr)
        if timer is not None and timer[0] <= due_s:
            return
        if timer is not None:
            timer[1].cancel()
            del self._timers[addr]
        if due_s < float("inf"):
            handle = asyncio.get_running_loop().call_at(due_s, self._tick, addr)
            self._timers[addr] = (due_s, handle)

    def _tick(self, addr: Any) -> None:
        self._timers.pop(addr, None)
        far = self._far.get(addr)
        if far is None:
            return
        for frame in far.tick(asyncio.get_running_loop().time()):
            if self._send(frame, addr):
                self.feedback += 1
        self._schedule(addr)

    def close(self) -> None:
        for _due_s, handle in self._timers.values():
            handle.cancel()
        self._timers.clear()

    def error_received(self, exc: Exception) -> None:
        self.errors += 1  # the sender went away (ICMP unreachable): nothing to do


def cmd_echo(args: argparse.Namespace) -> int:
    from flyer.commands.common import (
        duration_problem,
        install_signals,
        run_reporting_link_errors,
    )
    from flyer.link.mavlink import LinkError

    try:
        host, port = parse_host_port(args.listen)
    except ValueError as exc:
        print(f"--listen: {exc}", file=sys.stderr)
        return EXIT_USAGE
    if problem := duration_problem("--duration", args.duration):
        print(problem, file=sys.stderr)
        return EXIT_USAGE

    async def main() -> _Echo:
        loop = asyncio.get_running_loop()
        try:
            transport, echo = await loop.create_datagram_endpoint(
                _Echo, local_addr=(host, port)
            )
        except OSError as exc:
            raise LinkError(f"cannot listen on {host}:{port}: {exc.strerror or exc}") from None
        except (UnicodeError, ValueError) as exc:  # a host name the resolver refuses
            raise LinkError(f"cannot listen on {host}:{port}: {exc}") from None
        bound = transport.get_extra_info("sockname")
        print(f"flyer echo: listening on {bound[0]}:{bound[1]} (Ctrl-C to stop)",
              file=sys.stderr, flush=True)
        stop = asyncio.Event()
        install_signals(stop)
        try:
            await asyncio.wait_for(stop.wait(), args.duration)
        except TimeoutError:
            pass
        finally:
            echo.close()
            transport.close()
        return echo

    echo = run_reporting_link_errors(main, LinkError, "flyer echo")
    if echo is None:
        return EXIT_USAGE
    print(f"flyer echo: {echo.echoed} datagrams echoed"
          + (f", {echo.feedback} feedback frames sent" if echo.feedback else "")
          + f" to {len(echo.peers)} peer(s)"
          + (f", {echo.errors} send errors" if echo.errors else ""), file=sys.stderr)
    return EXIT_OK


def register(sub: Any) -> None:
    p = sub.add_parser(
        "echo", help="far end of latency-test: feedback at the command rate, or an echo"
    )
    p.add_argument("--listen", required=True, metavar="HOST:PORT",
                   help="address to listen on, e.g. 192.168.4.2:14600 (port 0: any free)")
    p.add_argument("--duration", type=float, default=None, metavar="SECONDS",
                   help="stop after this many seconds (default: until Ctrl-C)")
    p.set_defaults(handler=cmd_echo)
