"""The event loop flyer runs on and the real-time request."""

import asyncio
import errno
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from flyer.link import runtime

ROOT = Path(__file__).resolve().parents[2]


def test_uvloop_is_the_default_and_asyncio_a_choice():
    import uvloop

    async def on_uvloop() -> bool:
        return isinstance(asyncio.get_running_loop(), uvloop.Loop)

    assert runtime.run(on_uvloop) and runtime.run(on_uvloop, "uvloop")
    assert not runtime.run(on_uvloop, "asyncio")
    with pytest.raises(runtime.LoopUnavailable, match="unknown loop"):
        runtime.loop_factory("trio")


def test_without_uvloop_the_default_is_asyncio_and_asking_for_it_is_one_line(monkeypatch):
    monkeypatch.setitem(sys.modules, "uvloop", None)  # import fails, as on Windows
    assert runtime.loop_factory(None)[1] == "asyncio"
    with pytest.raises(runtime.LoopUnavailable, match="--loop asyncio"):
        runtime.loop_factory("uvloop")


def test_a_refused_realtime_request_says_why_and_never_raises(monkeypatch):
    def refuse(*_args):
        raise PermissionError(errno.EPERM, "Operation not permitted")

    monkeypatch.setattr(os, "sched_setscheduler", refuse)
    got = runtime.request_realtime()
    assert not got.granted and "CAP_SYS_NICE" in got.detail
    monkeypatch.delattr(os, "sched_setscheduler")
    assert not runtime.request_realtime().granted


def test_a_granted_request_is_sched_fifo(monkeypatch):
    calls = []
    monkeypatch.setattr(os, "sched_setscheduler", lambda pid, policy, param: calls.append(
        (pid, policy, param.sched_priority)))
    got = runtime.request_realtime(12)
    assert got.granted and calls == [(0, os.SCHED_FIFO, 12)]


def test_flyer_run_says_its_loop_and_once_whether_it_got_realtime(tmp_path):
    cfg = yaml.safe_load((ROOT / "configs" / "sim.yaml").read_text())
    cfg["records"] = {"enabled": False}
    path = tmp_path / "sim.yaml"
    path.write_text(yaml.safe_dump(cfg))
    proc = subprocess.run(
        [sys.executable, "-m", "flyer", "run", "--config", str(path), "--duration", "2",
         "--loop", "asyncio", "--realtime"],
        cwd=ROOT, capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stderr.count("real-time scheduling") == 1
    assert "loop=asyncio" in proc.stderr
    bad = subprocess.run([sys.executable, "-m", "flyer", "run", "--config", str(path),
                          "--loop", "tokio"], cwd=ROOT, capture_output=True, text=True,
                         timeout=60)  # fmt: skip
    assert bad.returncode == 2 and "Traceback" not in bad.stderr


def test_a_udp_port_in_use_says_why_on_uvloop_as_on_asyncio():
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as taken:
        taken.bind(("127.0.0.1", 0))
        port = taken.getsockname()[1]

        async def bind() -> OSError:
            loop = asyncio.get_running_loop()
            try:
                await loop.create_datagram_endpoint(asyncio.DatagramProtocol,
                                                    local_addr=("127.0.0.1", port))
            except OSError as exc:
                return exc
            raise AssertionError("bound a port in use")

        for name in runtime.LOOPS:
            exc = runtime.run(bind, name)
            assert exc.errno == errno.EADDRINUSE and exc.strerror, (name, exc)
