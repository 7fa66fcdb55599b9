# One step of a tracking controller (adaptive ADRC, ASSC, LADRC or PID).

# fault_code: why a step sent the safe command. The supervisor latches FAULT at once on the
# measurement's own faults (NaN, out of range, malformed, a kernel refusal), judges staleness
# by its own /joint_states timeout, and ignores the reference's (its FAULT expires the
# reference; docs/operations.md).
uint8 FAULT_NONE = 0
uint8 FAULT_NAN_MEASUREMENT = 1        # a measured angle is NaN or infinite
uint8 FAULT_OUT_OF_RANGE = 2           # a measured angle is outside the accepted range
uint8 FAULT_STALE_MEASUREMENT = 3      # the measurement is older than the staleness bound
uint8 FAULT_NO_MEASUREMENT = 4         # no /joint_states within the bound (realtime watchdog)
uint8 FAULT_MALFORMED_MEASUREMENT = 5  # /joint_states undecodable or with unexpected joints
uint8 FAULT_NO_REFERENCE = 6           # no reference trajectory (or a bad stamp)
uint8 FAULT_REFERENCE_EXPIRED = 7      # the reference trajectory ended before the stamp
uint8 FAULT_KERNEL = 8                 # the kernel refused the step (e.g. a bad dt)
#
# State ordering x = [q1, q2, q1dot, q2dot] (positions first, as Eq. (5) of the paper).
# Matrices are flattened row-major.

std_msgs/Header header           # stamp: the measurement instant this step used
string controller                # 'aadrc' | 'assc' | 'ladrc' | 'pid'

float64[2] q_ref_rad             # reference q* used in this step [rad]
float64[2] q_meas_rad            # measured joint positions used in this step [rad]
float64[2] tracking_error_rad    # e = q_meas - q* [rad]

float64[4] x_hat                 # estimated state [q1 rad, q2 rad, q1dot rad/s, q2dot rad/s]
float64[2] disturbance_hat_rad_s2  # estimated generalised disturbance xi-hat (Eq. 6) [rad/s^2]

# Observer injection gain L(t) (Eq. 8), observer_gain_rows x 2, row-major (column j = axis j).
# Rows follow the observer's state: 4 rows [q1, q2, q1dot, q2dot] for AADRC and ASSC;
# 6 rows [q1, q2, q1dot, q2dot, xi1, xi2] for the LADRC extended state observer; 0 for PID.
uint8 observer_gain_rows
float64[] observer_gain

# Disturbance approximation Lambda-hat(t) (Eqs. 6, 18), 2 x lambda_hat_cols, row-major.
# Columns [q1, q2, q1dot, q2dot, 1]: 5 for AADRC, 4 for ASSC (no offset), 0 otherwise.
uint8 lambda_hat_cols
float64[] lambda_hat
float64 gram_condition_number    # 2-norm condition number of the regularised, normalised
                                 # windowed Gram matrix actually factorised (Eq. 18); 0 if none

float64[2] effort_unsaturated_nm # control law output before saturation [N m]
float64[2] effort_nm             # command sent (after saturation), also fed to the observer [N m]
bool[2] saturated                # effort_nm != effort_unsaturated_nm
bool fault                       # this step produced the safe command (bad measurement or dt)
uint8 fault_code                 # why (FAULT_* below; FAULT_NONE when fault is false)

# Timing of this step in the live graph (NaN offline): wall time from the start of the step to
# the command handed to the middleware; the interval between the starts of this and the
# previous step minus the nominal period; the measurement's age when the step started
# (realtime, where stamps are wall-clock time).
float64 compute_time_s           # [s]
float64 period_error_s           # [s]
float64 input_latency_s          # [s]
