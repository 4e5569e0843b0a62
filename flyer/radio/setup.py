"""Read, set, verify and restore a pair of SiK radios from the ground radio's port, in an
order that cannot strand them (style.md habit 20; the SiK user guide's procedure):

1. find the ground radio (the config's baud, then the usual ones) and read both radios
   (ATI, ATI5; RTI, RTI5 over the air); no answer from the remote: it is out of reach,
   and nothing is changed on the local one;
2. the remote radio first (RTSn=X each, RT&W), then the local (ATSn=X, AT&W): until both
   reboot, both still run their old settings and the link stays up, so a refusal or a
   Ctrl-C here leaves a pair that still talks;
3. RTZ, a wait for it to leave (two TDM rounds: the firmware queues it for its window,
   and an ATZ right behind it would reboot the local radio first), then ATZ; the port is
   reopened at the new baud when SERIAL_SPEED changed;
4. wait for the link (RTI answered), read both back, compare with the target.

Every step is written to the journal (flyer.radio.journal) before the next begins. A
change cut short is finished or undone by the next `apply` or `restore`: when the
remote is out of reach and the journal says the two may run different settings, the
local radio is set to what the remote may run, one candidate after another, until the
link comes back (said as it is done).
"""

from __future__ import annotations

import asyncio
import contextlib
import os
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from flyer import sik_params as sp
from flyer.radio.at_session import AtError, AtSession, SerialLine, parse_ati5
from flyer.radio.journal import Journal
from flyer.radio.reading import PairReading, RadioReading, RadiosSeen

REMOTE_REPLY_S = 1.5  # an RT answer: two stock TDM rounds and a margin
REMOTE_TRIES = 3  # an RT command or its answer may be lost on the air
BOOT_S = 2.0  # a radio's reboot: silent, then its guard second starts
LINK_TIMEOUT_S = 20.0  # both rebooted: the link must be back within this
USUAL_BAUDS = (57600, 115200, 230400, 38400, 19200, 9600)


class RadioSetupError(Exception):
    """One line for the person: what happened and what each radio now holds."""


Say = Callable[[str], None]


@dataclass(frozen=True, slots=True)
class AutopilotPort:
    """The autopilot's serial port the air radio feeds, when flyer changes the two together
    (vehicle.radio_air_serial_speed, vehicle.radio_autopilot_port): its BAUD parameter and
    flyer's MAVLink identities."""

    param: str  # e.g. SERIAL1_BAUD
    speed: int  # the air radio's SERIAL_SPEED and this parameter's value (baud / 1000)
    source_system: int
    source_component: int
    target_system: int
    target_component: int


def targets_for(profile: Mapping[str, int], found: PairReading,
                autopilot: AutopilotPort | None = None) -> dict[str, dict[str, int]]:  # fmt: skip
    """Each radio's parameters with the profile in. SERIAL_SPEED is the ground radio's
    only: the air radio's must stay what the autopilot's telemetry port runs at, unless
    flyer changes the two together (`autopilot`: then both take its speed)."""
    assert found.remote is not None
    local = {**found.local.params, **profile}
    remote = {**found.remote.params, **{k: v for k, v in profile.items() if k != "SERIAL_SPEED"}}
    out = {"local": local, "remote": remote}
    if autopilot is not None:
        remote["SERIAL_SPEED"] = autopilot.speed
        out["autopilot"] = {autopilot.param: autopilot.speed}
    return out


def differences(target: Mapping[str, int], have: Mapping[str, int]) -> dict[str, int]:
    return {n: int(v) for n, v in target.items()
            if n != "FORMAT" and n in sp.DEFAULTS and int(have.get(n, -1)) != int(v)}  # fmt: skip


class RadioPort:
    """The ground radio's serial port, in command mode while this object is open."""

    def __init__(self, path: str, bauds: list[int], say: Say) -> None:
        self.path = path
        self.bauds = list(dict.fromkeys(bauds))
        self.say = say
        self.line: SerialLine | None = None
        self.session: AtSession | None = None

    @property
    def baud(self) -> int:
        return self.line.baud if self.line is not None else 0

    async def connect(self) -> None:
        """Open the port at the first baud a radio answers at; AtError when none does."""
        failures = []
        for baud in self.bauds:
            line = SerialLine(self.path, baud)
            line.open()
            session = AtSession(line)
            try:
                await session.enter()
            except AtError as exc:
                line.close()
                failures.append((baud, str(exc), line.bytes_in))
                continue
            self.line, self.session = line, session
            if baud != self.bauds[0]:
                self.say(f"the ground radio answered at {baud} baud, not {self.bauds[0]}")
            return
        if len(failures) == 1:
            raise AtError(failures[0][1])
        noisy = [str(b) for b, _, n in failures if n]
        tried = ", ".join(str(b) for b, _, _ in failures)
        hint = (f"; bytes came back at {', '.join(noisy)} baud but no OK (not a SiK radio, or "
                "SiK in its bootloader)") if noisy else "; nothing at all came back"  # fmt: skip
        raise AtError(f"no SiK radio on {self.path}: no OK after +++ at {tried} baud{hint}")

    async def close(self) -> None:
        if self.session is not None:
            await self.session.leave()
            await asyncio.sleep(0.05)  # let ATO leave before the port closes
        if self.line is not None:
            self.line.close()
        self.line = self.session = None

    def _s(self) -> AtSession:
        if self.session is None:
            raise AtError("the ground radio's port is not open")
        return self.session

    # ------------------------------------------------------------ reading
    async def read_local(self) -> RadioReading:
        s = self._s()
        banner = await s.command("ATI", done=lambda lines: len(lines) >= 1)
        lines = await s.command("ATI5", done=lambda ls: len(parse_ati5(ls)) >= len(sp.S_NAMES))
        params = parse_ati5(lines)
        missing = [n for n in sp.S_NAMES if n not in params]
        for name in missing:  # a short or cut answer: ask one at a time
            value = await self._number(f"ATS{sp.S_NAMES.index(name)}?", remote=False)
            if value is None:
                raise AtError(f"the ground radio did not say its {name} (ATI5 gave "
                              f"{len(params)} of {len(sp.S_NAMES)} parameters)")  # fmt: skip
            params[name] = value
        if not banner:
            raise AtError("the ground radio answered +++ but not ATI")
        return RadioReading(banner[0], params)

    async def read_remote(self, *, tries: int = REMOTE_TRIES) -> RadioReading | None:
        """The remote radio over the air; None when it does not answer (out of reach)."""
        s = self._s()
        banner: list[str] = []
        for _ in range(tries):
            banner = await s.command("RTI", timeout_s=REMOTE_REPLY_S,
                                     done=lambda lines: len(lines) >= 1)  # fmt: skip
            if banner:
                break
        if not banner:
            return None
        params: dict[str, int] = {}
        for _ in range(tries):
            lines = await s.command("RTI5", timeout_s=REMOTE_REPLY_S + 0.5,
                                    done=lambda ls: len(parse_ati5(ls)) >= len(sp.S_NAMES))
            params.update(parse_ati5(lines))
            if params:
                break
        for name in [n for n in sp.S_NAMES if n not in params]:
            # the remote's answer travels in one 252-byte packet: a long ATI5 is cut
            value = await self._number(f"RTS{sp.S_NAMES.index(name)}?", remote=True)
            if value is None:
                return None
            params[name] = value
        return RadioReading(banner[0], params)

    async def _number(self, text: str, *, remote: bool) -> int | None:
        s = self._s()
        for _ in range(REMOTE_TRIES if remote else 1):
            lines = await s.command(text, timeout_s=REMOTE_REPLY_S if remote else 0.6,
                                    done=lambda ls: any(x.isdigit() for x in ls))  # fmt: skip
            for x in lines:
                if x.isdigit():
                    return int(x)
        return None

    async def read(self) -> PairReading:
        local = await self.read_local()
        remote = await self.read_remote()
        return PairReading(self.path, self.baud, local, remote)

    # ------------------------------------------------------------ writing
    async def _ok(self, text: str, *, remote: bool) -> bool | None:
        """OK: True, ERROR: False, no answer: None."""
        s = self._s()
        for _ in range(REMOTE_TRIES if remote else 1):
            lines = await s.command(text, timeout_s=REMOTE_REPLY_S if remote else 0.6,
                                    done=lambda ls: "OK" in ls or "ERROR" in ls)  # fmt: skip
            if "OK" in lines:
                return True
            if "ERROR" in lines:
                return False
        return None

    async def set_param(self, name: str, value: int, *, remote: bool) -> None:
        prefix = "RT" if remote else "AT"
        which = "remote" if remote else "local"
        answer = await self._ok(f"{prefix}S{sp.S_NAMES.index(name)}={value}", remote=remote)
        if answer is None:
            raise _Unanswered(f"the {which} radio did not answer {prefix}S"
                              f"{sp.S_NAMES.index(name)}={value} ({name})")  # fmt: skip
        if not answer:
            raise _Refused(which, name, value)

    async def save(self, *, remote: bool) -> None:
        prefix = "RT" if remote else "AT"
        which = "remote" if remote else "local"
        answer = await self._ok(f"{prefix}&W", remote=remote)
        if not answer:
            raise _Unanswered(f"the {which} radio did not confirm {prefix}&W (save)")

    async def reboot_both(self, old: PairReading, new_local: Mapping[str, int]) -> None:
        """RTZ, wait for it to leave, ATZ; reopen at the new baud; back in command mode."""
        s = self._s()
        model = old.linked_model()
        round_s = model.cycle_s if model is not None else 0.3
        s.line.write(b"RTZ\r")
        # it waits for the ground radio's next transmit window: two rounds to be sure
        await asyncio.sleep(2 * round_s + 0.2)
        await self.reboot_local(new_local)

    async def reboot_remote(self, old: PairReading) -> None:
        """RTZ, and the time for it to leave and the radio to reboot."""
        model = old.linked_model()
        round_s = model.cycle_s if model is not None else 0.3
        self._s().line.write(b"RTZ\r")
        await asyncio.sleep(2 * round_s + 0.2 + BOOT_S)

    async def reboot_local(self, new_local: Mapping[str, int]) -> None:
        """ATZ; reopen at the baud it boots into; back in command mode."""
        s = self._s()
        s.line.write(b"ATZ\r")
        s.active = False
        await asyncio.sleep(BOOT_S)
        baud = sp.serial_baud(new_local)
        assert self.line is not None
        if baud != self.line.baud:
            self.say(f"the ground radio now runs at {baud} baud: reopening {self.path}")
        self.line.reopen(baud)
        self.session = AtSession(self.line)
        await self.session.enter()

    async def in_data_mode(self, work: Callable[[SerialLine], Any]) -> Any:
        """Leave command mode (ATO), run `work(line)` on the port in data mode (MAVLink
        to the autopilot), then back into command mode."""
        s = self._s()
        await s.leave()
        await asyncio.sleep(0.2)
        assert self.line is not None
        self.line.take()
        try:
            return await work(self.line)
        finally:
            self.session = AtSession(self.line)
            await self.session.enter()

    async def leave_command_mode(self) -> None:
        if self.session is not None:
            await self.session.leave()
            await asyncio.sleep(0.2)

    async def wait_link(self, timeout_s: float = LINK_TIMEOUT_S) -> RadioReading | None:
        """Poll RTI until the remote answers (the link is back) or `timeout_s` passes."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            remote = await self.read_remote(tries=1)
            if remote is not None:
                return remote
        return None


class _Refused(Exception):
    def __init__(self, which: str, name: str, value: int) -> None:
        super().__init__(f"the {which} radio refused {name}={value}")
        self.which, self.name, self.value = which, name, value


class _Unanswered(Exception):
    pass


# ---------------------------------------------------------------- the operations
def holdings_line(journal: Journal) -> str:
    h = journal.holdings()
    if not h:
        return ""
    line = f"local radio: {h['local']}; remote radio: {h['remote']}"
    return line + (f"; autopilot: {h['autopilot']}" if "autopilot" in h else "")


async def change(
    port: RadioPort,
    journal: Journal,
    op: str,
    target_of: Callable[[PairReading], dict[str, dict[str, int]]],
    say: Say,
    *,
    link_timeout_s: float = LINK_TIMEOUT_S,
    autopilot: AutopilotPort | None = None,
) -> PairReading:
    """Take both radios to `target_of(reading)` (apply, restore); the pair read back."""
    found = await port.read()
    if found.remote is None:
        found = await _relink(port, journal, found, say, link_timeout_s)
    assert found.remote is not None
    target = target_of(found)
    remote_changes = differences(target["remote"], found.remote.params)
    local_changes = differences(target["local"], found.local.params)
    tables = {"local": found.local.params, "remote": found.remote.params}
    ap_value: int | None = None
    if autopilot is not None and "autopilot" in target:
        ap_value, found = await _autopilot_now(port, journal, found, autopilot, say,
                                               link_timeout_s)  # fmt: skip
        tables = {"local": found.local.params, "remote": found.remote.params,  # type: ignore[union-attr]
                  "autopilot": {autopilot.param: ap_value}}  # fmt: skip
        remote_changes = differences(target["remote"], found.remote.params)  # type: ignore[union-attr]
    want_speed = target["remote"]["SERIAL_SPEED"]
    # it is heard at the air radio's rate: that is the rate it runs now
    ap_reboot = ap_value is not None and found.remote.params["SERIAL_SPEED"] != want_speed  # type: ignore[union-attr]
    if not remote_changes and not local_changes and not ap_reboot:
        say("both radios already hold it: nothing to change")
        if journal.pending:
            journal.done_step("done")
        return found
    journal.begin(op, target, tables)
    if ap_reboot:
        assert autopilot is not None
        await _autopilot_to(port, journal, autopilot, want_speed, say)
    say(f"remote radio: {sp.describe(remote_changes) or 'no change'}")
    say(f"local radio: {sp.describe(local_changes) or 'no change'}")
    try:
        for name, value in remote_changes.items():
            await port.set_param(name, value, remote=True)
        journal.done_step("remote_set")
        if remote_changes:
            journal.done_step("remote_saving")
            await port.save(remote=True)
        journal.done_step("remote_saved")
        try:
            for name, value in local_changes.items():
                await port.set_param(name, value, remote=False)
        except _Refused as refusal:
            await _undo_remote(port, found, remote_changes, journal, say)
            raise RadioSetupError(
                f"{refusal}: the firmware refuses it; the remote radio was set back to what "
                f"it had (saved), nothing else changed") from None
        journal.done_step("local_set")
        journal.done_step("local_saving")
        await port.save(remote=False)
        journal.done_step("local_saved")
    except _Refused as refusal:
        journal.done_step("started")
        raise RadioSetupError(
            f"{refusal}: the firmware refuses it; nothing was saved, both radios run what "
            "they had (the values set in RAM go at the next reboot)") from None
    except _Unanswered as exc:
        raise RadioSetupError(f"{exc}: {holdings_line(journal)}; run the same command again "
                              "(or `flyer radio restore`) once the radio answers") from None
    await port.reboot_both(found, target["local"])
    journal.done_step("local_reboot_sent")
    say("both radios rebooted: waiting for the link")
    remote = await port.wait_link(link_timeout_s)
    if remote is None:
        raise RadioSetupError(
            f"the link did not come back within {link_timeout_s:g} s after the reboot: "
            f"{holdings_line(journal)}; `flyer radio restore` (or the same command again) "
            "tries to find the remote radio at either setting")
    local = await port.read_local()
    now = PairReading(port.path, port.baud, local, remote)
    wrong = {**{f"local {n}": v for n, v in differences(target["local"], local.params).items()},
             **{f"remote {n}": v for n, v in differences(target["remote"], remote.params).items()}}
    if wrong:
        raise RadioSetupError("read back after the reboot, not as set: " + ", ".join(
            f"{k} should be {v}" for k, v in wrong.items()))
    if autopilot is not None and ap_value is not None:
        # the air radio and the autopilot's port: the vehicle must be heard through them
        await port.leave_command_mode()
        assert port.line is not None
        if not await _link_for(port.line, autopilot).heard(VEHICLE_BACK_S):
            raise RadioSetupError(
                f"both radios hold it and link, but the vehicle is not heard in "
                f"{VEHICLE_BACK_S:g} s: its {autopilot.param} does not run what the air radio "
                f"runs ({want_speed}): {holdings_line(journal)}; `flyer radio restore` sets "
                "the air radio to what the autopilot may run")
        say(f"the vehicle is heard through the air radio at {sp.SERIAL_SPEEDS[want_speed]} baud")
    journal.done_step("done")
    return now


VEHICLE_BACK_S = 8.0  # an autopilot's reboot and its first heartbeat over the new link


def _link_for(line: SerialLine, autopilot: AutopilotPort) -> Any:
    from flyer.radio.autopilot_port import AutopilotLink

    return AutopilotLink(line, source_system=autopilot.source_system,
                         source_component=autopilot.source_component,
                         target_system=autopilot.target_system,
                         target_component=autopilot.target_component)  # fmt: skip


async def _autopilot_now(port: RadioPort, journal: Journal, found: PairReading,
                         autopilot: AutopilotPort, say: Say,
                         link_timeout_s: float) -> tuple[int, PairReading]:  # fmt: skip
    """The autopilot's BAUD parameter over the link; when it is not heard and flyer's own
    change may have split its rate from the air radio's, the air radio is set to each rate
    the autopilot may run until it is heard."""

    async def read(line: SerialLine) -> float | None:
        link = _link_for(line, autopilot)
        if not await link.heard(3.0):
            return None
        return await link.read(autopilot.param)

    value = await port.in_data_mode(read)
    if value is not None:
        return int(value), found
    assert found.remote is not None
    rates = []
    for tables in (journal.target, journal.before):
        rate = (tables or {}).get("autopilot", {}).get(autopilot.param)
        if rate is not None and rate not in rates and rate != found.remote.params["SERIAL_SPEED"]:
            rates.append(rate)
    if not rates:  # flyer never set the autopilot's port: nothing to go by
        raise RadioSetupError(
            f"the vehicle is not heard over the link (or did not answer {autopilot.param}): "
            "flyer cannot set its port's rate: nothing was changed")
    for rate in rates:
        say(f"the vehicle is not heard: setting the air radio to {sp.SERIAL_SPEEDS.get(rate)} "
            f"baud, which the autopilot may run since flyer's last {journal.op or 'change'}")
        await port.set_param("SERIAL_SPEED", rate, remote=True)
        await port.save(remote=True)
        await port.reboot_remote(found)
        remote = await port.wait_link(link_timeout_s)
        found = PairReading(port.path, port.baud, found.local, remote)
        if remote is None:
            continue
        value = await port.in_data_mode(read)
        if value is not None:
            say("the vehicle is heard again")
            return int(value), found
    raise RadioSetupError(
        "the vehicle is not heard at any rate its port may run: "
        f"{holdings_line(journal)}; check the vehicle's power and its {autopilot.param}")


async def _autopilot_to(port: RadioPort, journal: Journal, autopilot: AutopilotPort,
                        speed: int, say: Say) -> None:  # fmt: skip
    """The autopilot's port to `speed` (set, verified, rebooted) while the old rates talk."""
    from pymavlink.dialects.v20 import ardupilotmega as mavlink2

    async def work(line: SerialLine) -> str | None:
        link = _link_for(line, autopilot)
        stored = await link.set(autopilot.param, speed)
        if stored is None or int(stored) != speed:
            return (f"the autopilot did not store {autopilot.param}={speed} (its echo: "
                    f"{stored}): nothing was changed on the radios")
        journal.done_step("autopilot_set")
        result = await link.reboot()
        if result != mavlink2.MAV_RESULT_ACCEPTED:
            return (f"the autopilot did not reboot (MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN: "
                    f"{'no answer' if result is None else result}): its {autopilot.param} is "
                    f"{speed}, taken at its next boot; the radios are unchanged: reboot the "
                    "vehicle by hand, then run this again")
        journal.done_step("autopilot_rebooting")
        return None

    problem = await port.in_data_mode(work)
    if problem is not None:
        raise RadioSetupError(problem)
    say(f"the autopilot's {autopilot.param} is {speed} and it reboots into it")


async def _undo_remote(port: RadioPort, found: PairReading, changed: Mapping[str, int],
                       journal: Journal, say: Say) -> None:  # fmt: skip
    assert found.remote is not None
    for name in changed:
        with contextlib.suppress(_Refused, _Unanswered):
            await port.set_param(name, found.remote.params[name], remote=True)
    with contextlib.suppress(_Unanswered):
        await port.save(remote=True)
    journal.done_step("started")
    say("remote radio set back to its old settings (saved)")


async def _relink(port: RadioPort, journal: Journal, found: PairReading, say: Say,
                  link_timeout_s: float) -> PairReading:  # fmt: skip
    """The remote does not answer. If flyer's own change may have split the pair, set the
    local radio to what the remote may run until the link is back; else change nothing."""
    if not journal.pending or journal.target is None or journal.before is None:
        raise RadioSetupError(
            f"the remote radio does not answer over the air (RTI, {REMOTE_TRIES} tries): it "
            "is out of reach (off, too far, or at other settings): nothing was changed on "
            "the local radio")
    say(f"the remote radio does not answer; the last {journal.op} stopped after "
        f"'{journal.step}': {holdings_line(journal)}")
    candidates = [journal.target["remote"], journal.before["remote"]]
    if journal.op == "restore":
        candidates.reverse()
    tried: list[str] = []
    for remote_may_run in candidates:
        air = {n: remote_may_run[n] for n in sp.MUST_MATCH if n in remote_may_run}
        changes = differences(air, found.local.params)
        label = sp.describe(air, ("AIR_SPEED", "MAX_WINDOW", "ECC", "NETID"))
        if not changes:
            tried.append(label)
            continue
        say(f"setting the local radio to what the remote may run ({label}) to find it")
        for name, value in changes.items():
            await port.set_param(name, value, remote=False)
        await port.save(remote=False)
        local_after = {**found.local.params, **changes}
        await port.reboot_local(local_after)
        remote = await port.wait_link(link_timeout_s)
        local = await port.read_local()
        found = PairReading(port.path, port.baud, local, remote)
        if remote is not None:
            say("the link is back")
            return found
        tried.append(label)
    raise RadioSetupError(
        "the remote radio does not answer at any setting it may run (" + "; ".join(tried)
        + f"): {holdings_line(journal)}; power the vehicle's radio and try again")


# ---------------------------------------------------------------- reading, before a flight
ARMED_LISTEN_S = 3.0  # a heartbeat a second, at two bauds: 1.5 s each, one chance or two


async def vehicle_armed(port: str, bauds: list[int], target_system: int) -> bool | None:
    """Listen on the port for the vehicle's HEARTBEAT at each of `bauds` in turn (the
    ground radio may still run another than the link's): armed (True), not (False), not
    heard at any (None). The port is opened and closed again: command mode comes after."""
    from pymavlink.dialects.v20 import ardupilotmega as mavlink2

    for baud in dict.fromkeys(bauds):
        line = SerialLine(port, baud)
        try:
            line.open()
        except AtError:
            return None  # the command that follows says why the port cannot open
        codec: Any = mavlink2.MAVLink(None)
        codec.robust_parsing = True
        deadline = time.monotonic() + ARMED_LISTEN_S / len(set(bauds))
        try:
            while time.monotonic() < deadline:
                await line.wait_bytes(deadline - time.monotonic())
                for msg in codec.parse_buffer(line.take()) or []:
                    if (msg.get_type() == "HEARTBEAT" and msg.get_srcSystem() == target_system
                            and msg.type != mavlink2.MAV_TYPE_GCS):  # fmt: skip
                        return bool(msg.base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED)
        finally:
            line.close()
    return None


def port_problem(port: str, baud: int) -> str | None:
    """Why the ground radio's port cannot be opened at all (None: it opens), said before
    flyer listens for a heartbeat on it: a missing port is the config's or the cable's, not
    something the radios did."""
    if not os.path.exists(port):  # a dangling link (a stale emulator's) included
        return f"{port}: no such device (the radio unplugged, or the path wrong?)"
    line = SerialLine(port, baud)
    try:
        line.open()
    except AtError as exc:
        return str(exc)
    line.close()
    return None


ARMED_REFUSAL = ("the vehicle reports itself armed: flyer does not touch the radios of an "
                 "armed vehicle (command mode stops its telemetry for seconds)")


async def read_radios(port: str, bauds: list[int], target_system: int, say: Say) -> RadiosSeen:
    """Both radios' settings, or why they were not read (armed, no radio): never raises
    for the radio, and leaves the ground radio in data mode. `bauds[0]` is the link's own
    (kept: a radio found at another is a deaf link, RadiosSeen.baud_problem)."""
    armed = await vehicle_armed(port, bauds[:2], target_system)
    if armed:
        return RadiosSeen(port, problem="not read: " + ARMED_REFUSAL, link_baud=bauds[0])
    radio = RadioPort(port, bauds, say)
    try:
        await radio.connect()
        return RadiosSeen(port, await radio.read(), link_baud=bauds[0])
    except AtError as exc:
        return RadiosSeen(port, problem=str(exc), link_baud=bauds[0])
    finally:
        await radio.close()
