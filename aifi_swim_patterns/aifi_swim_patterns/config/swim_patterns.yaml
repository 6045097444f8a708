# Hand-tuned swim patterns of Aifi: the chapter's "manual tuning" (section 6.3),
# the start point Theta_0 of the policy-gradient learning. ROS --params-file
# format; swim_pattern_node loads this file by default, and a --params-file of
# your own overrides any of it. Ranges and meanings: aifi_swim_patterns/params.py
# (or `ros2 param describe /aifi/swim_pattern_node <name>`).
#
# Measured in the default tank (tests/test_swim_patterns*.py): cruise_straight
# swims at about 0.48 body lengths per second; the sharp turn turns the head
# about 45-50 degrees from rest, against up to about 130 degrees found inside
# the ranges by random search.
/**:
  ros__parameters:
    cruise:
      frequency: 1.5       # Hz
      c1: 0.25             # y(x,t) = (c1 x + c2 x^2) sin(k x - 2 pi f t)
      c2: 1.6
      wave_number: 8.0     # rad/m
    cruise_turn:
      offset: 0.45         # rad on every joint, toward the turn (radius ~0.1 m)
      veer_offset: 0.15    # rad, cruise_veer_left/right: a wide turn
    sharp_turn:
      bend_1: 0.5          # rad, toward the turn
      bend_2: 0.8
      bend_3: 1.0
      return_1: -0.3       # rad; negative overshoots to the other side
      return_2: -0.3
      return_3: -0.3
      bend_duration: 0.5   # s
      return_duration: 0.3 # s
    depth:
      pump: 0.3            # of full (gentle: keep_level holds depth with it)
      cog: 0.1             # of travel
    generator:
      servo_rate_limit: 8.0   # rad/s
      turn_settle_time: 1.0   # s of glide before a sharp turn is done
