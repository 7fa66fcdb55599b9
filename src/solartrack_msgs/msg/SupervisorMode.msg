# The supervisor's active mode: what the controller is made to follow (docs/operations.md).
#
# Published on every transition on /solartrack/supervisor/mode, latched (transient local,
# depth 1): a late subscriber gets the current mode at once.

uint8 TRACK = 0                  # the sun reference
uint8 STOW = 1                   # the stow pose (night, wind or operator)
uint8 MANUAL = 2                 # an operator's target pose or jog
uint8 HOLD = 3                   # keep the pose the mount was brought to rest at
uint8 FAULT = 4                  # the controller's safe command; only ~/reset leaves it

std_msgs/Header header           # stamp: the instant of the transition (graph time)
uint8 mode                       # one of the constants above
string mode_name                 # 'TRACK', 'STOW', ...
uint8 previous_mode
string cause                     # why the transition happened, one line
string[] stow_causes             # the stow conditions present: 'wind', 'night', 'operator'
string fault_cause               # what latched FAULT (empty otherwise)
float64 wind_gust_m_s            # 3 s running mean of the wind speed at the transition [m/s]
float64 wind_mean_m_s            # the longer running mean the release is judged on [m/s]
float64 bridge_end_s             # graph time the reference reaches its target (0: none) [s]
uint32 transitions               # transitions since the node started
