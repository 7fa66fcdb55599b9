# One wind speed sample (an anemometer, or the plant's wind model in simulation).

std_msgs/Header header           # stamp: the instant of the sample (graph time)
float64 speed_m_s                # horizontal wind speed [m/s]
float64 direction_rad            # direction it comes from, clockwise from north; NaN if unknown [rad]
