# expect: safety.input_hover_s: must be longer than inputs.paddles.max_age_s (0.5): hands level first, then hover, got 0.2
safety:
  input_hover_s: 0.2
inputs:
  paddles:
    max_age_s: 0.5
