# Parameters of the solartrack graph for the paper's scenario (Palomino-Resendiz et al.,
# Mathematics 9 (2021) 2871, Section 4): day 93 at 19.12 N, 99.12 W, Cooper's sun path, the
# plant of Eq. (38), 1 ms samples. Every parameter, its range and its meaning:
# `ros2 param describe /<node> <name>`, or docs/graph.md.
#
#   ros2 run solartrack_control controller --ros-args --params-file config/graph.yaml
#
# The controllers' gains are not repeated here: their defaults are the paper's configuration
# with the project's decisions (docs/control.md), the same numbers `solartrack simulate`
# uses. Override one like any parameter, e.g. `-p aadrc.l1:=2.0` or, in this file,
#   controller:
#     ros__parameters:
#       aadrc:
#         l1: 2.0

sun_reference:
  ros__parameters:
    scenario: paper            # paper | site (then latitude_deg, longitude_deg, start_utc)
    algorithm: cooper          # cooper (the paper) | spa (NREL SPA through pvlib)
    night: follow              # follow the formula below the horizon (the paper) | stow
    start_solar_h: 11.0        # window, local apparent solar time on day 93 [h]
    end_solar_h: 13.0
    time_base: table           # table: the window at its UTC time | now: replayed from start
    publish_rate_hz: 10.0

plant:
  ros__parameters:
    mode: realtime             # realtime | lockstep (publishes /clock; others use_sim_time)
    case: undisturbed          # undisturbed | disturbed | test_bed
    sensor: encoder            # 1440 counts/rev on the joint shaft | ideal
    noise_std_rad: 0.0
    seed: 0
    dt_s: 0.001
    command_timeout_s: 0.05    # realtime: no command for this long -> zero torque

controller:
  ros__parameters:
    algorithm: aadrc:service   # aadrc | assc | ladrc | pid, optionally :preset (aadrc = the paper)
    trigger: measurement       # a tick per /joint_states message | timer
    stale_after_s: 0.05        # older or missing measurements -> the safe command [s]
    restart_after_s: 0.1       # good again after a longer fault: state restarted [s]

metrics:
  ros__parameters:
    dt_s: 0.001
    settle_s: 300.0            # the settled metrics leave out the start-up transient [s]
    join: latest               # stamp (lockstep) | latest (realtime)
    publish_period_s: 1.0
