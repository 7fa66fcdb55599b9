# The AADRC's error/energy trade-off, for both presets: the paper's configuration (aadrc) and the
# service design (aadrc:service, docs/control.md 5.3), on the paper's day 93 at its site, with
# the Chen load, one hour across solar noon. Axes: the control poles (K^T, Eq. (13)), the target
# observer gain L* (Eq. (8)) and the least-squares window nu (Eqs. (16)-(18)), on a grid that
# holds both designs and their neighbourhoods: 2 presets x 5 x 3 x 2 = 60 runs. The paper's
# choice is k_poles_rad_s [0.01304594488, 68.98695405512] (the roots of s^2 + 69 s + 0.9:
# kp = 0.9, kd = 69), l_star_ab [40, 1400], window_s 0.25; the service design's is
# k_poles_rad_s [20, 20] ((s + w_c)^2, w_c = 20 rad/s), l_star_ab [240, 14400]
# ((s + w_o)^2, w_o = 120 rad/s), window_s 0.1. Each preset keeps its own other fields (L(0),
# the approach-rate bound, xi_max). The adaptation gain l1 had no visible effect in the earlier
# grid of the paper preset (Spearman |rho| < 0.03), so it stays at 0.1.
#
#   .venv/bin/solartrack sweep config/sweeps/aadrc-gains.yaml --out runs/aadrc-gains
#   .venv/bin/solartrack sweep report runs/aadrc-gains
#
# Results and run time on the build machine: docs/studies.md.
base:
  case: disturbed
  start: "11:30"
  end: "12:30"
  settle: 300
error_bound_deg: 0.35          # report: best = least energy with a settled max error within it
grid:
  controller: [aadrc, "aadrc:service"]
  # Poles -a, -b of each axis' error dynamics s^2 + kd s + kp (kp = a b, kd = a + b). [1/s]
  aadrc.k_poles_rad_s: [[0.01304594488, 68.98695405512], [0.1, 68.98695405512],
                        [10.0, 10.0], [20.0, 20.0], [40.0, 40.0]]
  # L* = (l_a, l_b) per axis: observer polynomial s^2 + l_a s + l_b: the paper's, and
  # (s + w_o)^2 with w_o = 60 and 120 rad/s.
  aadrc.l_star_ab: [[40.0, 1400.0], [120.0, 3600.0], [240.0, 14400.0]]
  aadrc.window_s: [0.1, 0.25]
