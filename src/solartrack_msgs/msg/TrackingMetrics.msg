# Running tracking and estimation metrics, integrated at every control sample since the start.
# Index 0 = azimuth, 1 = elevation.

std_msgs/Header header

uint64 samples                          # number of control samples integrated
float64 duration_s                      # integrated time [s]

float64[2] error_rms_rad                # RMS of q - q* per axis [rad]
float64[2] error_max_abs_rad            # max |q - q*| per axis [rad]
float64 pointing_error_rms_rad          # RMS great-circle angle between pointing and sun [rad]
float64 pointing_error_max_rad          # max great-circle angle [rad]

# Estimation index J = integral of ||x - x_hat||^2 dt (Section 4.2), needs the true state
# (simulation only; NaN otherwise). Units mix rad^2 s and rad^2/s.
float64 estimation_index

# Collector loss from pointing error (not in the paper): integral of the clear-sky direct
# normal irradiance (pvlib's Ineichen model at the run's site) times (1 - cos pointing error)
# dt, over the same samples as the fields above [Wh/m^2]; NaN where the irradiance is unknown.
float64 dni_loss_wh_m2
