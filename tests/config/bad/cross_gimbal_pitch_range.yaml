# expect: feedback.gimbal.pitch_min_deg: must be below feedback.gimbal.pitch_max_deg (0), got 0
feedback:
  gimbal:
    pitch_min_deg: 0
    pitch_max_deg: 0
