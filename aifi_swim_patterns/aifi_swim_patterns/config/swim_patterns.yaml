# Hand-tuned swim patterns of Aifi: the chapter's "manual tuning" (section 6.3),
# the start point Theta_0 of the policy-gradient learning. ROS --params-file
# format; swim_pattern_node loads this file by default, and a --params-file of
# your own overrides any of it. Ranges and meanings: aifi_swim_patterns/params.py
# (or `ros2 param describe /aifi/swim_pattern_node <name>`).
#
# What these swim like on the default (reactive) hydrodynamics, measured by
# `aifi physics`: docs/physics.md.
/**:
  ros__parameters:
    cruise:
      frequency: 0.8       # Hz
      c1: 0.149            # y(x,t) = (c1 x + c2 x^2) sin(k x - 2 pi f t)
      c2: 0.946
      wave_number: 8.0     # rad/m
    cruise_turn:
      offset: 0.6          # rad on every joint, toward the turn
      veer_offset: 0.2     # rad, cruise_veer_left/right: a wide turn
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
      turn_offset_rate: 1.0   # rad/s: the offset into and out of a tight cruise turn
      offset_rate: 0.5        # rad/s: the offset within the veers' range
