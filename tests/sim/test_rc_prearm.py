"""The simulated vehicle's RC pre-arm and SYS_STATUS RC receiver bits, as ArduCopter has
them: "RC not found" only with FS_THR_ENABLE on, the RC arming check on and no receiver
ever seen (ArduCopter/AP_Arming_Copter.cpp rc_throttle_failsafe_checks); RC_RECEIVER
present once seen, healthy while not in radio failsafe (ArduCopter/GCS_Copter.cpp)."""

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav
from sim_gcs import FAST

RC = mav.MAV_SYS_STATUS_SENSOR_RC_RECEIVER


async def _prearm_texts(gcs) -> list[str]:
    mark = gcs.mark()
    ack = await gcs.command(mav.MAV_CMD_RUN_PREARM_CHECKS)
    assert ack.result == mav.MAV_RESULT_ACCEPTED
    status = await gcs.request(mav.MAVLINK_MSG_ID_SYS_STATUS)  # after the texts
    return [str(m.text) for m in gcs.since(mark, "STATUSTEXT")], status


@pytest.mark.parametrize(("params", "said"), [
    ({}, True),  # stock: FS_THR_ENABLE 1, ARMING_CHECK 1 (all)
    ({"FS_THR_ENABLE": 0}, False),  # the throttle failsafe off: the check is skipped
    ({"ARMING_CHECK": 0}, False),
    ({"ARMING_CHECK": 64}, True),  # only the RC checks
    ({"ARMING_CHECK": 2}, False),  # the barometer's only
])  # fmt: skip
async def test_rc_not_found_needs_the_throttle_failsafe_and_the_rc_check(sim, params, said):
    cfg = FAST.model_copy(update={"rc_transmitter": False, "params": params})
    _vehicle, gcs = await sim(cfg)
    texts, status = await _prearm_texts(gcs)
    assert ("PreArm: RC not found" in texts) == said, texts
    # never seen: the receiver is not even present, so neither enabled nor healthy
    assert not status.onboard_control_sensors_present & RC
    assert not status.onboard_control_sensors_enabled & RC
    assert not status.onboard_control_sensors_health & RC


async def test_a_receiver_seen_then_lost_is_present_unhealthy_and_not_rc_not_found(sim):
    vehicle, gcs = await sim(FAST)
    status = await gcs.request(mav.MAVLINK_MSG_ID_SYS_STATUS)
    assert status.onboard_control_sensors_present & RC
    assert status.onboard_control_sensors_health & RC
    vehicle.rc.transmitter_on = False  # the safety pilot's transmitter dies after boot
    texts, status = await _prearm_texts(gcs)
    assert "PreArm: RC not found" not in texts  # has_had_rc_receiver() stays true
    assert status.onboard_control_sensors_present & RC
    assert not status.onboard_control_sensors_health & RC  # in radio failsafe
