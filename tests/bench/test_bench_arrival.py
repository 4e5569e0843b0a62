"""benchmarks.arrival's matching of stamps across the processes, on made-up stamps: the
latency it reports is the one the stamps say (no rig, no clock)."""

import math

import pytest

from benchmarks.arrival import (
    change_latency_s,
    first_uses,
    head_change_latency_s,
    setpoint_frames,
    stream,
    telemetry_latency_s,
    uplink_latency_s,
)


def test_a_setpoint_is_matched_to_the_newest_write_of_its_frame_number():
    # frame number 7 written twice, 256 frames apart: the setpoint used the second
    writes = [(7, 1.000), (8, 1.020), (7, 6.120), (8, 6.140)]
    setpoints = [(6.125, 40, 7), (6.150, 41, 8), (6.160, 42, -1)]  # -1: no person's sample
    frames = setpoint_frames(setpoints, writes)
    assert [(round(t_out - t_w, 6), mseq) for t_out, mseq, t_w in frames] == [
        (0.005, 40), (0.010, 41)]


def test_a_frame_sent_again_counts_once_from_its_first_setpoint():
    frames = [(1.035, 2, 1.000), (1.002, 1, 1.000), (1.036, 3, 1.034)]
    assert first_uses(frames) == [(1.002, 1, 1.000), (1.036, 3, 1.034)]


def test_a_change_of_the_hands_waits_for_the_first_setpoint_that_used_a_new_frame():
    switches = [(1.0, 1), (1.5, 0), (2.0, 1)]
    # (out s, frame written s): at 1.0 the first frame of the change is written, the
    # setpoint at 1.010 still used an older frame, the one at 1.043 the new one
    used = [(0.9, 0.89), (1.010, 0.98), (1.043, 1.0), (1.51, 1.5), (2.2, 2.1)]
    latency, missed = change_latency_s(switches, used)
    assert [round(x, 6) for x in latency] == [0.043, 0.010]
    assert missed == 0  # the change at 2.0 is the last: no whole interval, not counted


def test_a_change_never_carried_before_the_next_one_is_missed():
    switches = [(1.0, 1), (1.5, 0), (2.0, 1)]
    used = [(0.9, 0.89), (1.4, 0.98), (1.6, 1.55), (2.5, 2.4)]
    latency, missed = change_latency_s(switches, used)
    assert missed == 1  # nothing of the change at 1.0 went out before 1.5
    assert [round(x, 6) for x in latency] == [0.1]


def test_a_change_of_head_pose_is_found_in_the_gimbal_commands():
    switches = [(1.0, 1), (1.5, 0), (2.0, 1)]
    yaw_a, yaw_b = 0.0, math.radians(30)
    gimbal = [(0.98, yaw_a), (1.01, yaw_a), (1.03, yaw_b), (1.49, yaw_b), (1.52, yaw_a),
              (2.1, yaw_b), (math.nan, math.nan)][:-1]
    latency, missed = head_change_latency_s(switches, gimbal)
    assert [round(x, 6) for x in latency] == [0.03, 0.02]
    assert missed == 0


def test_telemetry_is_matched_on_message_and_sequence_and_split_at_flyer():
    # the vehicle sent ATTITUDE seq 5 twice (wrapped) and LOCAL_POSITION_NED seq 6
    sent = [(30, 5, 0.100), (30, 5, 2.100), (32, 6, 2.101)]
    # flyer received both at 2.1004 / 2.1014; one platform frame at 2.1020 shows them;
    # the kernel's stamp of the second reads 0.2 ms before the vehicle's (within slack)
    platform = [(2.1020, [(30, 5, 2.1004), (32, 6, 2.1008)])]
    got = telemetry_latency_s(platform, sent)
    assert [round(x, 6) for x in got["total"]] == [0.002, 0.001]
    assert [round(x, 6) for x in got["link"]] == [0.0004, -0.0002]
    assert [round(x, 6) for x in got["flyer"]] == [0.0016, 0.0012]


def test_the_uplink_splits_the_hand_to_vehicle_time_at_flyers_bytes():
    frames = [(1.010, 200, 1.000), (1.043, 201, 1.034)]
    # 99: never sent in the windows; the second 200: flyer's next packet numbered 200,
    # sent after the windows (flyer's stamps end there, the vehicle's do not)
    received = [(200, 1.130), (201, 1.150), (99, 1.2), (200, 8.0)]
    got = uplink_latency_s(frames, received)
    assert [round(x, 6) for x in got["total"]] == [0.13, 0.116]
    assert [round(x, 6) for x in got["flyer"]] == [0.01, 0.009]


def test_the_stream_counts_setpoints_a_second_and_their_spacing():
    ts = [i / 30.0 for i in range(331)]  # 11 s at 30 Hz
    got = stream(ts)
    assert got["counted_s"] == pytest.approx(10.0)
    assert got["per_s"] == pytest.approx(30.0)
    assert got["max_in_1s"] == 30
    assert got["interval_p50_ms"] == pytest.approx(1000 / 30)
    bursty = sorted(ts + [t + 0.001 for t in ts[:60]])  # a burst of 60 more in 2 s
    assert stream(bursty)["max_in_1s"] == 60
