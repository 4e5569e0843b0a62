"""The checks of `flyer preflight`: pure functions, an Observation and the config in, one
Check (PASS / WARN / FAIL, the reason in a person's words, what to do) out.

Thresholds are named constants with the reason they are what they are; docs/preflight.md
lists every check.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from pymavlink.dialects.v20 import ardupilotmega as mav

from flyer.config import Config
from flyer.mapping.authority import binding_lines, vehicle_authority
from flyer.mapping.limits import limit_names
from flyer.preflight.observation import DeviceSeen, Observation
from flyer.preflight.result import FAIL, PASS, WARN, Check, worst
from flyer.vehicle.diagnosis import ignored_cause, own_id_line, signing_verdict, sysid_is_gcs
from flyer.vehicle.modes import COPTER_GUIDED, copter_mode_name, switch_position

LOSS_WARN_PCT = 5.0  # above this the link is poor before the flight even starts
GPS_FIX_3D = 3
GPS_MIN_SATS = 6  # below this ArduPilot's position estimate is marginal (GPS_HDOP_GOOD)
BATTERY_FAIL_PCT = 30  # a field day's flight starts on a charged battery
BATTERY_WARN_PCT = 70
GUID_TIMEOUT_WARN_S = 5.0  # the longest ArduCopter allows (its @Range 0.1 5)
BANK_WARN_SHARE = 0.9  # a bank bound under 90 % of the config's: noticeably wider turns
PADDLE_RANGE_DEG = 20.0  # each paddle must reach this far up and down when swept
PADDLE_REST_DEG = 3.0  # at rest it must read this close to level (calibration's neutral)
EKF_READY = (mav.EKF_ATTITUDE | mav.EKF_VELOCITY_HORIZ | mav.EKF_POS_HORIZ_REL
             | mav.EKF_POS_HORIZ_ABS)  # fmt: skip

# the vehicle's own failsafes, a backstop to flyer's
ARDUPILOT_FAILSAFES = ("FS_GCS_ENABLE", "FS_THR_ENABLE", "FS_THR_VALUE", "FS_OPTIONS",
                       "GUID_TIMEOUT", "FENCE_ENABLE", "FENCE_TYPE", "FENCE_ACTION",
                       "FENCE_ALT_MAX", "FENCE_RADIUS", "RTL_ALT")  # fmt: skip
# who the GCS failsafe watches (GCS::sysid_is_gcs, libraries/GCS_MAVLink/GCS.cpp): read,
# not required (SYSID_MYGCS before ArduPilot's 2025 rename, MAV_GCS_SYSID_HI since 4.7)
ARDUPILOT_GCS_IDS = ("MAV_GCS_SYSID", "MAV_GCS_SYSID_HI", "SYSID_MYGCS")
ARDUPILOT_BACKSTOP = (*ARDUPILOT_FAILSAFES, "FLTMODE_CH", *(f"FLTMODE{n}" for n in range(1, 7)),
                      *ARDUPILOT_GCS_IDS)  # fmt: skip
# AC_Fence.h: FENCE_TYPE bits; FENCE_ACTION 0 is AC_FENCE_ACTION_REPORT_ONLY
FENCE_TYPE_ALT_MAX, FENCE_TYPE_CIRCLE = 1, 2
FENCE_ACTION_REPORT_ONLY = 0
# ArduCopter/Parameters.cpp FS_OPTIONS bit 2: "Continue if in Guided on RC failsafe"
# (Copter::FailsafeOption::RC_CONTINUE_IF_GUIDED); there is no GUIDED bit for the GCS failsafe
FS_OPTION_RC_CONTINUE_IF_GUIDED = 4
# PX4: data link loss action, RC loss action, offboard loss timeout, geofence action and
# distances (0: off), return altitude (src/modules/navigator, commander *_params.c)
PX4_BACKSTOP = ("NAV_DLL_ACT", "NAV_RCL_ACT", "COM_OF_LOSS_T", "GF_ACTION", "GF_MAX_VER_DIST",
                "GF_MAX_HOR_DIST", "RTL_RETURN_ALT")  # fmt: skip


def param_names(cfg: Config) -> list[str]:
    """Every parameter preflight reads: the limits, the backstop, the profile."""
    a = cfg.vehicle.autopilot
    backstop = PX4_BACKSTOP if a == "px4" else ARDUPILOT_BACKSTOP
    limits = limit_names(a)
    return list(dict.fromkeys([*limits, *backstop, *cfg.vehicle.params]))


def _enum_name(enum: str, value: int, prefix: str) -> str:
    entry = mav.enums[enum].get(value)
    return entry.name.removeprefix(prefix) if entry is not None else str(value)


def _no_link(name: str, obs: Observation) -> Check | None:
    if obs.link_error is not None:
        return Check(name, FAIL, "cannot check: no link to the vehicle (see link)")
    if obs.heartbeat is None:
        return Check(name, FAIL, "cannot check: no heartbeat from the vehicle (see link)")
    return None


def _effective(cfg: Config, obs: Observation) -> dict[str, float]:
    """The values as `flyer run` leaves them: the vehicle's, with the profile set. A
    non-finite value (NaN, inf: a float off the wire) is no reading: left out, as unread."""
    values = {n: v for n, v in obs.params.items() if v is not None and math.isfinite(v)}
    values.update(cfg.vehicle.params)
    return values


def _nonfinite_names(cfg: Config, obs: Observation) -> list[str]:
    return [n for n, v in obs.params.items()
            if v is not None and not math.isfinite(v) and n not in cfg.vehicle.params]  # fmt: skip


def _nonfinite(cfg: Config, obs: Observation) -> list[str]:
    """The vehicle's answers that are no number (NaN, inf), the profile's names aside."""
    return [f"{n} {v}" for n, v in obs.params.items()
            if v is not None and not math.isfinite(v) and n not in cfg.vehicle.params]  # fmt: skip


# ---------------------------------------------------------------------- link
def check_link(cfg: Config, obs: Observation) -> Check:
    v = cfg.vehicle
    if obs.link_error is not None:
        return Check("link", FAIL, f"{obs.link_error}")
    if obs.heartbeat is None:
        why = ""
        f = obs.facts
        if f is not None and f.rejected:
            why = (f"; {f.rejected} packets arrived but flyer dropped each for its signing "
                   "(see signing)")
        elif f is not None and f.other_autopilots:
            s, c = f.other_autopilots[0]
            why = (f"; an autopilot heartbeats as system {s} component {c}: set "
                   "vehicle.target_system to it")
        hint = "(is the vehicle powered, the radio paired, the baud rate right?)"
        if deaf := _deaf_radio(cfg, obs):  # known, not guessed: the likely cause
            hint = f"(likely cause: {deaf})"
        return Check("link", FAIL, f"no heartbeat from system {v.target_system} on "
                     f"{obs.link_url} in {obs.waited_s:g} s{why} {hint}")
    hb = obs.heartbeat
    autopilot = _enum_name("MAV_AUTOPILOT", hb.autopilot, "MAV_AUTOPILOT_")
    kind = _enum_name("MAV_TYPE", hb.vehicle_type, "MAV_TYPE_")
    parts = [f"system {hb.system} component {hb.component}, {autopilot} {kind}"]
    if obs.autopilot_version is not None:
        major, minor, patch, vtype = obs.autopilot_version
        parts.append(f"firmware {major}.{minor}.{patch} {vtype}")
    parts.append(f"mode {hb.mode}")
    notes: list[str] = []
    status = PASS
    px4 = hb.autopilot == mav.MAV_AUTOPILOT_PX4
    if px4 != (v.autopilot == "px4"):
        status = FAIL
        notes.append(f"the vehicle is {autopilot} but vehicle.autopilot is {v.autopilot}: "
                     "modes and parameters would be read wrong")
    if obs.rtt_ms is not None:
        parts.append(f"round trip {obs.rtt_ms:g} ms")
    else:
        status = worst((status, WARN))
        notes.append("TIMESYNC unanswered: no round trip to measure")
    if obs.loss_pct is not None:
        parts.append(f"loss {obs.loss_pct:g} %")
        if obs.loss_pct > LOSS_WARN_PCT:
            status = worst((status, WARN))
            notes.append(f"loss {obs.loss_pct:g} % on the ground already (over "
                         f"{LOSS_WARN_PCT:g} %): antennas, distance, another radio on the net id")
    if obs.radio is not None:
        r = obs.radio
        parts.append(f"radio rssi {r['rssi']}/{r['remrssi']} noise {r['noise']}/{r['remnoise']}")
    if obs.autopilot_version is None:
        notes.append("no AUTOPILOT_VERSION answered: firmware version unknown")
    f = obs.facts
    if f is not None and f.own_id_packets:
        status = worst((status, WARN))
        notes.append(own_id_line(v.source_system, f.own_id_packets, f.own_id_component))
    for line in obs.budget_warnings:
        status = worst((status, WARN))
        notes.append(f"radio budget: {line}")
    return Check("link", status, ", ".join(parts), tuple(notes),
                 {"url": obs.link_url, "rtt_ms": obs.rtt_ms, "loss_pct": obs.loss_pct,
                  "radio": obs.radio, "version": obs.autopilot_version})  # fmt: skip


def _deaf_radio(cfg: Config, obs: Observation) -> str | None:
    """The ground radio found at another baud than the link opens (None: not so, or not
    known)."""
    if obs.radios is None:
        return None
    return obs.radios.baud_problem(cfg.vehicle.radio_profile or {})


# ------------------------------------------------------------------- signing
def check_signing(cfg: Config, obs: Observation) -> Check:
    if obs.link_error is not None or obs.facts is None:
        return Check("signing", FAIL, "cannot check: no link to the vehicle (see link)")
    status, reason = signing_verdict(obs.facts)
    f = obs.facts
    return Check("signing", status, reason, details={
        "we_sign": f.we_sign, "signed_in": f.signed_in, "good": f.good_signatures,
        "bad_signature": f.bad_signatures, "rejected": f.rejected})


# ---------------------------------------------------------- commands answered
def check_commands(cfg: Config, obs: Observation) -> Check:
    if obs.link_error is not None or obs.facts is None:
        return Check("commands answered", FAIL, "cannot check: no link to the vehicle")
    f = obs.facts
    answered = [f"{k}: {a}" for k, a in obs.answers.items()]
    # a request that needs an answer: a parameter read, a command's ACK (AUTOPILOT_VERSION's
    # REQUEST_MESSAGE, RUN_PREARM_CHECKS); TIMESYNC alone is answered by some radios and
    # routers too, and says nothing of commands
    params = any(v is not None for v in obs.params.values())
    acked = [k for k, a in obs.answers.items() if k != "TIMESYNC" and k != "parameter reads"
             and a != "no answer"]  # fmt: skip
    if params or acked or obs.autopilot_version is not None:
        return Check("commands answered", PASS, "the vehicle answers (" + "; ".join(answered)
                     + ")", details={"answers": dict(obs.answers)})
    if obs.timesync_answered > 0:
        return Check("commands answered", WARN, "only TIMESYNC was answered: no parameter "
                     "read, no command (AUTOPILOT_VERSION) got an answer; "
                     + ignored_cause(f), details={"answers": dict(obs.answers)})
    return Check("commands answered", FAIL, "nothing flyer asked got an answer: "
                 + ignored_cause(f), details={"answers": dict(obs.answers)})


# -------------------------------------------------------------- vehicle health
def _sensor_names(mask: int) -> list[str]:
    names = []
    for bit, entry in mav.enums["MAV_SYS_STATUS_SENSOR"].items():
        if bit & mask and bit != mav.MAV_SYS_STATUS_PREARM_CHECK and bit & (bit - 1) == 0:
            names.append(entry.name.removeprefix("MAV_SYS_STATUS_").removeprefix("SENSOR_"))
    return names


def check_health(cfg: Config, obs: Observation) -> Check:
    gone = _no_link("vehicle health", obs)
    if gone is not None:
        return gone
    fails: list[str] = []
    warns: list[str] = []
    good: list[str] = []
    if obs.ekf_flags is None:
        fails.append("no EKF_STATUS_REPORT answered")
    elif obs.ekf_flags & EKF_READY != EKF_READY:
        missing = [e.name.removeprefix("EKF_") for b, e in mav.enums["EKF_STATUS_FLAGS"].items()
                   if b & EKF_READY & ~obs.ekf_flags]  # fmt: skip
        fails.append(f"estimator not ready: no {', '.join(missing)} (EKF_STATUS_REPORT)")
    else:
        good.append("estimator ready")
    if obs.gps is None:
        fails.append("no GPS_RAW_INT answered")
    else:
        fix, sats = obs.gps
        if fix < GPS_FIX_3D:
            fails.append(f"GPS: no 3D fix (fix type {fix}, {sats} satellites)")
        elif sats < GPS_MIN_SATS:
            warns.append(f"GPS: 3D fix on {sats} satellites only (under {GPS_MIN_SATS})")
        else:
            good.append(f"GPS 3D fix, {sats} satellites")
    if obs.sensors is None:
        fails.append("no SYS_STATUS answered")
    else:
        present, enabled, health = obs.sensors
        bad = _sensor_names(present & enabled & ~health)
        if bad:
            fails.append("sensors unhealthy: " + ", ".join(bad))
        else:
            good.append("sensors healthy")
    if obs.battery is not None:
        volts, pct = obs.battery
        text = " ".join(x for x in (f"{volts:.1f} V" if volts else "", f"{pct} %" if pct is not
                                    None else "") if x)  # fmt: skip
        if pct is not None and pct < BATTERY_FAIL_PCT:
            fails.append(f"battery {text}: under {BATTERY_FAIL_PCT} %, charge it")
        elif pct is not None and pct < BATTERY_WARN_PCT:
            warns.append(f"battery {text}: under {BATTERY_WARN_PCT} % at the start of a flight")
        elif text:
            good.append(f"battery {text}")
    if obs.prearm_texts:
        texts = "; ".join(dict.fromkeys(obs.prearm_texts))
        fails.append(f"the vehicle would refuse to arm: {texts}")
    elif obs.prearm_ok is False:
        warns.append("SYS_STATUS says the pre-arm checks fail, with no reason given")
    else:
        good.append("no PreArm messages")
    if obs.heartbeat is not None and obs.heartbeat.armed:
        warns.append("the vehicle is armed already")
    status = FAIL if fails else WARN if warns else PASS
    reason = "; ".join(fails + warns) if fails or warns else ", ".join(good)
    return Check("vehicle health", status, reason, details={
        "ekf_flags": obs.ekf_flags, "gps": obs.gps, "battery": obs.battery,
        "prearm_texts": obs.prearm_texts, "prearm_ok": obs.prearm_ok})


# ----------------------------------------------------------------- parameters
def _gcs_failsafe_watches(flyer_sysid: int, values: dict[str, float]) -> str | None:
    """Why the vehicle's GCS failsafe does not watch flyer, or None: only a heartbeat from
    a GCS system id (MAV_GCS_SYSID..) arms it and keeps it quiet (GCS_Common.cpp
    handle_heartbeat), so with another id flyer's loss never sets it off."""
    name = "MAV_GCS_SYSID" if "MAV_GCS_SYSID" in values else "SYSID_MYGCS"
    lo = values.get(name)
    if lo is None:
        return None  # neither read: the firmware's own default, unknown here
    hi = values.get("MAV_GCS_SYSID_HI")
    if sysid_is_gcs(flyer_sysid, lo, hi):
        return None
    watched = f"{lo:g}" if hi is None or hi <= lo else f"{lo:g}..{hi:g}"
    return (f"the vehicle's GCS failsafe watches system {watched} ({name}), not flyer's "
            f"{flyer_sysid} (vehicle.source_system): flyer's heartbeat does not count, so "
            f"when flyer or its radio dies the failsafe does not start; set {name} "
            f"{flyer_sysid} (a range up to QGroundControl's 255 with MAV_GCS_SYSID_HI 255 "
            "counts its heartbeat too, which then hides flyer's loss)")


def _backstop_ardupilot(cfg: Config, values: dict[str, float]) -> list[str]:
    s = cfg.safety
    out = []

    def have(name: str) -> float | None:
        return values.get(name)

    gcs = have("FS_GCS_ENABLE")
    if gcs is not None and int(gcs) == 0:
        out.append("the vehicle's GCS failsafe is off (FS_GCS_ENABLE 0): if flyer or its "
                   "radio dies mid-flight, the vehicle hovers after GUID_TIMEOUT until the "
                   "safety pilot takes over; set FS_GCS_ENABLE 1 (RTL) or 5 (LAND)")
    elif gcs is not None:
        watched = _gcs_failsafe_watches(cfg.vehicle.source_system, values)
        if watched is not None:
            out.append(watched)
    thr = have("FS_THR_ENABLE")
    if thr is not None and int(thr) == 0:
        out.append("the RC failsafe is off (FS_THR_ENABLE 0): a transmitter that dies does "
                   "nothing; set FS_THR_ENABLE 1 (RTL)")
    options = have("FS_OPTIONS")
    if options is not None and int(options) & FS_OPTION_RC_CONTINUE_IF_GUIDED:
        out.append(f"FS_OPTIONS {options:g} has bit 2 (4, continue if in Guided on RC "
                   "failsafe): with the safety pilot's transmitter dead the vehicle stays in "
                   "flyer's hands; clear bit 2")
    guid = have("GUID_TIMEOUT")
    if guid is not None and guid > GUID_TIMEOUT_WARN_S:
        out.append(f"GUID_TIMEOUT {guid:g} s: the vehicle flies a stale setpoint that long")
    fence = have("FENCE_ENABLE")
    if fence is not None and int(fence) == 0:
        out.append(f"the vehicle's own fence is off (FENCE_ENABLE 0): flyer's "
                   f"{s.geofence_radius_m:g} m / {s.geofence_ceiling_m:g} m fence has no "
                   "backstop if flyer fails; set FENCE_ENABLE 1 with FENCE_RADIUS and "
                   "FENCE_ALT_MAX at or beyond flyer's")
    elif fence is not None:
        alt, radius = have("FENCE_ALT_MAX"), have("FENCE_RADIUS")
        kind, action = have("FENCE_TYPE"), have("FENCE_ACTION")
        if action is not None and int(action) == FENCE_ACTION_REPORT_ONLY:
            out.append("the vehicle's fence only reports a breach (FENCE_ACTION 0): no "
                       "backstop; set FENCE_ACTION 1 (RTL or Land)")
        if kind is not None and not int(kind) & FENCE_TYPE_ALT_MAX:
            alt = None  # not enforced: its value says nothing
            out.append(f"FENCE_TYPE {kind:g} has no altitude fence (bit 0, 1): nothing stops "
                       "the vehicle above flyer's ceiling; add 1 to FENCE_TYPE")
        if kind is not None and not int(kind) & FENCE_TYPE_CIRCLE:
            radius = None
            out.append(f"FENCE_TYPE {kind:g} has no circle fence (bit 1, 2): FENCE_RADIUS is "
                       "not enforced; add 2 to FENCE_TYPE")
        if alt is not None and alt < s.geofence_ceiling_m:
            out.append(f"FENCE_ALT_MAX {alt:g} m is under flyer's ceiling "
                       f"(safety.geofence_ceiling_m {s.geofence_ceiling_m:g}): the vehicle's "
                       "fence would break the flight first; raise it or lower the ceiling")
        if radius is not None and radius < s.geofence_radius_m:
            out.append(f"FENCE_RADIUS {radius:g} m is inside flyer's fence "
                       f"(safety.geofence_radius_m {s.geofence_radius_m:g}); raise it or "
                       "shrink flyer's")
    rtl = have("RTL_ALT")
    if rtl is not None and rtl / 100.0 < s.floor_m:
        out.append(f"RTL_ALT {rtl:g} cm returns at {rtl / 100:g} m, under flyer's floor "
                   f"(safety.floor_m {s.floor_m:g}); set RTL_ALT to "
                   f"{s.floor_m * 100 + 500:g} or more")
    return out


def _backstop_px4(cfg: Config, values: dict[str, float]) -> list[str]:
    s = cfg.safety
    out = []
    if values.get("NAV_DLL_ACT") == 0:
        out.append("the data-link-loss failsafe is off (NAV_DLL_ACT 0): set it to 2 (Return)")
    if values.get("NAV_RCL_ACT") == 0:
        out.append("the RC-loss failsafe is off (NAV_RCL_ACT 0)")
    if values.get("GF_ACTION") == 0:
        out.append("the vehicle's geofence does nothing (GF_ACTION 0)")
    ver, hor = values.get("GF_MAX_VER_DIST"), values.get("GF_MAX_HOR_DIST")
    if ver is not None and 0 < ver < s.geofence_ceiling_m:
        out.append(f"GF_MAX_VER_DIST {ver:g} m is under flyer's ceiling {s.geofence_ceiling_m:g}")
    if hor is not None and 0 < hor < s.geofence_radius_m:
        out.append(f"GF_MAX_HOR_DIST {hor:g} m is inside flyer's fence {s.geofence_radius_m:g}")
    rtl = values.get("RTL_RETURN_ALT")
    if rtl is not None and rtl < s.floor_m:
        out.append(f"RTL_RETURN_ALT {rtl:g} m is under flyer's floor {s.floor_m:g} m")
    return out


def check_params(cfg: Config, obs: Observation) -> Check:
    gone = _no_link("parameters", obs)
    if gone is not None:
        return gone
    if obs.params and all(v is None for v in obs.params.values()):
        return Check("parameters", FAIL, "the vehicle answered no parameter read (see commands "
                     "answered)")
    fails: list[str] = []
    notes: list[str] = []
    profile = cfg.vehicle.params
    for name in profile:
        if obs.params.get(name) is None:
            fails.append(f"vehicle.params.{name}: the vehicle has no such parameter (no "
                         "PARAM_VALUE)")
    fails.extend(obs.params_problems)
    to_set = [f"{n} {obs.params[n]:g} -> {v:g}" for n, v in profile.items()
              if obs.params.get(n) is not None and not math.isclose(obs.params[n] or 0.0, v,
                                                                    rel_tol=1e-6)]  # fmt: skip
    nonfinite = _nonfinite(cfg, obs)
    if obs.params_applied is not None and not obs.params_problems:
        notes.append(f"profile set and verified now (--apply-params): {len(profile)} values")
    elif to_set:
        notes.append("flyer run sets at connect: " + ", ".join(to_set))
    values = _effective(cfg, obs)
    px4 = cfg.vehicle.autopilot == "px4"
    backstop = _backstop_px4(cfg, values) if px4 else _backstop_ardupilot(cfg, values)
    names = PX4_BACKSTOP if px4 else ARDUPILOT_FAILSAFES
    unread = [n for n in names if obs.params.get(n) is None]
    if unread:
        backstop.append("not answered: " + ", ".join(unread))
    if nonfinite:
        backstop.append("answered with no number, read as unread: " + ", ".join(nonfinite))
    status = FAIL if fails else WARN if backstop else PASS
    if fails or backstop:
        reason = "; ".join(fails + backstop)
    else:
        shown = ", ".join(f"{n} {values[n]:g}" for n in names if n in values)
        reason = (f"profile of {len(profile)} holds or will be set; failsafes as a backstop: "
                  f"{shown}") if profile else f"failsafes as a backstop: {shown}"
    return Check("parameters", status, reason, tuple(notes),
                 {"read": dict(obs.params), "applied": obs.params_applied})


# --------------------------------------------------------------- safety pilot
# RC_Channel's mode switch read (libraries/RC_Channel/RC_Channel.cpp read_mode_switch, as
# RC_ModeSwitch::readSwitch before it): a PWM at or under 900 or at or over 2200 is "an
# error condition", no switch position at all
SWITCH_PWM_MIN, SWITCH_PWM_MAX = 900, 2200
RC_RECEIVER = mav.MAV_SYS_STATUS_SENSOR_RC_RECEIVER


def _receiver(obs: Observation) -> str | None:
    """Why SYS_STATUS says the safety pilot has no RC, or None. ArduCopter sets the
    RC_RECEIVER bit present and enabled once a receiver was ever seen, healthy while it is
    not in radio failsafe (ArduCopter/GCS_Copter.cpp update_vehicle_sensor_status_flags);
    a vehicle that never sets it present says nothing either way (PX4, older firmware)."""
    if obs.sensors is None:
        return None
    present, _enabled, health = obs.sensors
    if present & RC_RECEIVER and not health & RC_RECEIVER:
        return ("the vehicle says its RC receiver is unhealthy (SYS_STATUS RC_RECEIVER: in "
                "radio failsafe): the safety pilot's transmitter is off or out of range")
    return None


def check_safety_pilot(cfg: Config, obs: Observation) -> Check:
    gone = _no_link("safety pilot", obs)
    if gone is not None:
        return gone
    if obs.rc is None:
        return Check("safety pilot", FAIL, "no RC_CHANNELS answered: cannot tell whether the "
                     "safety pilot's transmitter is on")
    count, pwm, _rssi = obs.rc
    if count == 0:
        return Check("safety pilot", FAIL, "no RC: the safety pilot's transmitter is off or "
                     "not bound (RC_CHANNELS carries no channel); switch it on before anything")
    unhealthy = _receiver(obs)
    if unhealthy is not None:
        return Check("safety pilot", FAIL, f"RC_CHANNELS carry {count} channels, but "
                     f"{unhealthy}")
    auto = cfg.vehicle.auto_takeoff.enabled
    hb = obs.heartbeat
    assert hb is not None
    if cfg.vehicle.autopilot == "px4":
        if hb.mode == "OFFBOARD" and not auto:
            return Check("safety pilot", WARN, f"transmitter on ({count} channels), but the "
                         "vehicle is in OFFBOARD already")
        return Check("safety pilot", PASS, f"transmitter on ({count} channels), mode {hb.mode}")
    values = _effective(cfg, obs)
    bad = [n for n in ("FLTMODE_CH", *(f"FLTMODE{n}" for n in range(1, 7)))
           if n in _nonfinite_names(cfg, obs)]  # fmt: skip
    if bad:
        return Check("safety pilot", WARN, f"transmitter on ({count} channels), but "
                     f"{', '.join(bad)} answered with no number: the mode switch is unknown")
    channel = int(values.get("FLTMODE_CH", 5))  # ArduCopter's default: channel 5
    if not 1 <= channel <= min(count, len(pwm)):
        return Check("safety pilot", WARN, f"transmitter on ({count} channels), but the mode "
                     f"switch channel FLTMODE_CH {channel} is not among them")
    modes = {n: int(values[f"FLTMODE{n}"]) for n in range(1, 7) if f"FLTMODE{n}" in values}
    if len(modes) == 6 and all(m == COPTER_GUIDED for m in modes.values()):
        return Check("safety pilot", FAIL, f"transmitter on ({count} channels), but every "
                     "switch position selects GUIDED (FLTMODE1-6): the safety pilot cannot "
                     "take the vehicle back from flyer; put a manual mode (STABILIZE, "
                     "ALT_HOLD, LOITER) on at least one position")
    raw = pwm[channel - 1]
    if raw <= SWITCH_PWM_MIN or raw >= SWITCH_PWM_MAX:
        return Check("safety pilot", FAIL, f"transmitter on ({count} channels), but the mode "
                     f"switch (channel {channel}) reads PWM {raw}: no valid switch reading "
                     f"(ArduPilot ignores {SWITCH_PWM_MIN} or under, {SWITCH_PWM_MAX} or over); "
                     "the channel is not the switch, or the receiver is in failsafe")
    position = switch_position(raw)
    selected = modes.get(position)
    name = copter_mode_name(selected) if selected is not None else "?"
    guided_at = [n for n, m in modes.items() if m == COPTER_GUIDED]
    where = (f"transmitter on ({count} channels), mode switch (channel {channel}, PWM "
             f"{raw}) at position {position}: {name}")
    if selected == COPTER_GUIDED and not auto:
        return Check("safety pilot", FAIL, where + ": the safety pilot takes off in a manual "
                     "mode and switches to GUIDED to hand over; put the switch on another "
                     "position")
    if hb.mode == "GUIDED" and not auto:
        return Check("safety pilot", WARN, where + "; the vehicle is in GUIDED already")
    if not guided_at and not auto:
        return Check("safety pilot", WARN, where + "; no switch position selects GUIDED "
                     "(FLTMODE1-6): the safety pilot cannot hand the vehicle to flyer")
    hand = f"; GUIDED at position {guided_at[0]}" if guided_at else (
        "; flyer sets GUIDED itself (vehicle.auto_takeoff)")
    return Check("safety pilot", PASS, where + hand, details={"rc_pwm": list(pwm[:count])})


# ------------------------------------------------------------------- devices
def _device(cfg: Config, d: DeviceSeen) -> Check:
    name = d.role
    if d.role == "gimbal":
        if d.answer == "ACCEPTED":
            return Check(name, PASS, f"{d.where}: ACCEPTED")
        why = " (no mount configured on the vehicle? MNT1_TYPE)" if d.answer == "FAILED" else ""
        return Check(name, FAIL, f"{d.where}: {d.answer}{why}: the camera will not follow")
    if d.kind in ("scripted", "none"):
        return Check(name, PASS, d.answer or d.kind)
    if not d.opened:
        return Check(name, FAIL, f"{d.where}: {d.error or 'did not open'} (plugged in? the "
                     "path under /dev/serial/by-id/?)")
    if d.role == "platform":
        if d.samples:
            return Check(name, PASS, f"{d.where}: port open, {d.answer}")
        return Check(name, FAIL, f"{d.where}: {d.error}")
    if d.samples == 0:
        return Check(name, FAIL, f"{d.where}: open, but no valid frame arrived ({d.rejected} "
                     "rejected): the baud rate, the protocol (inputs.paddles.source), the wiring")
    unit = "poses" if d.role == "head tracker" else "frames"
    rate = f"{d.samples} {unit} at {d.rate_hz:g} Hz" if d.rate_hz else f"{d.samples} {unit}"
    if d.role != "paddles":
        if d.rate_hz is not None and d.wanted_hz and d.rate_hz < d.wanted_hz:
            return Check(name, WARN, f"{d.where}: {rate}, slower than {d.wanted_hz:g} Hz: "
                         "samples will age out (max_age_s)")
        return Check(name, PASS, f"{d.where}: {rate}")
    problems: list[str] = []
    warns: list[str] = []
    for side, rng, rest in (("left", d.left_range_deg, d.left_rest_deg),
                            ("right", d.right_range_deg, d.right_rest_deg)):  # fmt: skip
        if rng is None or rest is None:
            continue
        low, high = rng
        if low > -PADDLE_RANGE_DEG or high < PADDLE_RANGE_DEG:
            problems.append(f"the {side} paddle moved only {low:g}..{high:g} deg (not past "
                            f"+-{PADDLE_RANGE_DEG:g}): was it moved through its range? "
                            f"(else inputs.paddles.{side}.gain or the wiring)")
        if abs(rest) > PADDLE_REST_DEG:
            warns.append(f"the {side} paddle reads {rest:g} deg at rest, not level: its "
                         f"calibration's neutral_deg is off (flyer calibrate paddles)")
    if d.rate_hz is not None and d.wanted_hz and d.rate_hz < d.wanted_hz:
        warns.append(f"{d.rate_hz:g} Hz is slower than {d.wanted_hz:g} Hz: samples will age "
                     "out (inputs.paddles.max_age_s)")
    ranges = (f"left {d.left_range_deg[0]:g}..{d.left_range_deg[1]:g} deg, right "
              f"{d.right_range_deg[0]:g}..{d.right_range_deg[1]:g} deg, at rest "
              f"{d.left_rest_deg:g} / {d.right_rest_deg:g}") if d.left_range_deg and \
        d.right_range_deg else ""  # fmt: skip
    base = f"{d.where}: {rate}; {ranges}"
    if problems:
        return Check(name, FAIL, base + "; " + "; ".join(problems + warns))
    if warns:
        return Check(name, WARN, base + "; " + "; ".join(warns))
    return Check(name, PASS, base)


def check_devices(cfg: Config, obs: Observation) -> list[Check]:
    out = []
    for d in obs.devices:
        c = _device(cfg, d)
        out.append(Check(c.name, c.status, c.reason, c.notes, {
            "where": d.where, "opened": d.opened, "error": d.error, "samples": d.samples,
            "rejected": d.rejected, "rate_hz": d.rate_hz, "left_range_deg": d.left_range_deg,
            "right_range_deg": d.right_range_deg, "answer": d.answer}))
    return out


# ------------------------------------------------------------------- envelope
def check_envelope(cfg: Config, obs: Observation) -> Check:
    s, c = cfg.safety, cfg.controller
    base = (f"floor {s.floor_m:g} m (pushed up to {s.floor_max_mps:g} m/s), fence "
            f"{s.geofence_radius_m:g} m radius and {s.geofence_ceiling_m:g} m ceiling about "
            f"home, speed at most {s.max_speed_mps:g} m/s, climb {s.max_climb_mps:g}, descent "
            f"{s.max_descent_mps:g}")
    flown = vehicle_authority(cfg, _effective(cfg, obs))
    auth, missing = flown.authority, flown.missing
    bank = math.degrees(auth.max_bank_rad)
    turn = (f"; at {auth.speed_mps:g} m/s the vehicle's limits leave a bank of {bank:.1f} deg "
            f"(of {c.max_bank_deg:g})")
    notes = tuple(binding_lines(auth))
    details = auth.as_dict()
    if len(missing) >= len(limit_names(cfg.vehicle.autopilot)):
        return Check("envelope", WARN, base + "; the vehicle's limits are unknown (no "
                     "parameter answered): flyer flies within the config's own", notes, details)
    if missing:  # a bank computed partly from the config's limits is not the vehicle's
        return Check("envelope", WARN, base + turn + f"; {len(missing)} of the vehicle's "
                     f"limits unknown ({', '.join(missing)}: not answered, nor in "
                     "vehicle.params): the config's own stand in for them", notes, details)
    if bank < BANK_WARN_SHARE * c.max_bank_deg or auth.speed_mps < c.speed_mps - 1e-6:
        return Check("envelope", WARN, base + turn + ": wider turns than the config's",
                     notes, details)
    return Check("envelope", PASS, base + turn, notes, details)


# --------------------------------------------------------------------- radios
def check_radios(cfg: Config, obs: Observation) -> Check:
    """The SiK radios against vehicle.radio_profile, with what their settings give."""
    from flyer import sik_params as sp
    from flyer.latency.sik_estimate import StreamSizes, estimate

    seen = obs.radios
    profile = cfg.vehicle.radio_profile or {}
    if seen is None or seen.reading is None:
        why = seen.problem if seen is not None else "not read"
        return Check("radios", WARN, f"the radios' settings are unknown: {why}",
                     ("`flyer radio show --config ...` reads them",))
    r = seen.reading
    keys = ("AIR_SPEED", "MAX_WINDOW", "ECC", "SERIAL_SPEED")
    parts = [f"local {sp.describe(r.local.params, keys)}"]
    notes: list[str] = []
    status = PASS
    if deaf := seen.baud_problem(profile):  # `flyer run` refuses this link: so does this
        status = FAIL
        notes.append(deaf)
    if r.remote is None:
        return Check("radios", worst((status, WARN)), parts[0] + "; the remote radio does not "
                     "answer over the air (out of reach, or at other settings)",
                     (*notes, "`flyer radio show` once the vehicle's radio is on"))
    parts.append(f"remote {sp.describe(r.remote.params, keys)}")
    off = {end: d for end, d in seen.differs(profile).items() if d}
    if off:
        status = worst((status, WARN))
        for end, diff in off.items():
            notes.append(f"the {end} radio differs from vehicle.radio_profile: " + ", ".join(
                f"{n} (profile {v})" for n, v in diff.items()) + ": `flyer radio apply`")
    model = r.linked_model()
    details: dict[str, object] = {"radios": seen.as_dict(), "differs": off}
    if model is not None:
        est = estimate(model, rate_hz=cfg.vehicle.rate_hz, telemetry_hz=cfg.vehicle.telemetry_hz,
                       gimbal=cfg.feedback.gimbal.enabled, sizes=StreamSizes.measured(),
                       seconds=10)  # fmt: skip
        parts.append(f"by the model one way: hand -> vehicle p50 {est.up_p50_ms:.0f} ms, "
                     f"vehicle -> platform p50 {est.down_p50_ms:.0f} ms")
        details["model"] = est.as_dict()
        if est.down_lost_pct > 1 or est.up_lost_pct > 1:
            status = worst((status, WARN))
            notes.append(f"flyer's stream does not fit these settings: {est.down_lost_pct:.0f} % "
                         f"of the telemetry and {est.up_lost_pct:.0f} % of the setpoints lost "
                         "by the model")
    return Check("radios", status, "; ".join(parts), tuple(notes), details)


CHECKS: tuple[Callable[[Config, Observation], Check], ...] = (
    check_link, check_signing, check_commands, check_health, check_params,
    check_safety_pilot,
)


def run_checks(cfg: Config, obs: Observation) -> list[Check]:
    """Every check, in the checklist's order."""
    radios = [check_radios(cfg, obs)] if obs.radios is not None else []
    return [*(f(cfg, obs) for f in CHECKS), *radios, *check_devices(cfg, obs),
            check_envelope(cfg, obs)]


__all__ = ["param_names", "run_checks"]
