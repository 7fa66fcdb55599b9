# The AADRC's error/energy trade-off and where the paper's gains sit on it: the control poles
# (K^T, Eq. (13)), the target observer gain L* (Eq. (8)), the adaptation gain l1 and the
# least-squares window nu (Eqs. (16)-(18)) on a grid, on the paper's day 93 at its site, with
# the Chen load, one hour across solar noon: 4 x 3 x 3 x 3 = 108 runs. The paper's choice is
# k_poles_rad_s [0.01304594488, 68.98695405512] (the roots of s^2 + 69 s + 0.9: kp = 0.9,
# kd = 69), l_star_ab [40, 1400], l1 = 0.1, window_s = 0.25 (docs/control.md).
#
#   .venv/bin/solartrack sweep config/sweeps/aadrc-gains.yaml --out runs/aadrc-gains
#   .venv/bin/solartrack sweep report runs/aadrc-gains
#
# Results and run time on the build machine: docs/studies.md.
base:
  controller: aadrc
  case: disturbed
  start: "11:30"
  end: "12:30"
  settle: 300
error_bound_deg: 0.35          # report: best = least energy with a settled max error within it
grid:
  # Poles -a, -b of each axis' error dynamics s^2 + kd s + kp (kp = a b, kd = a + b). [1/s]
  aadrc.k_poles_rad_s: [[0.01304594488, 68.98695405512], [0.1, 68.98695405512],
                        [0.01304594488, 34.5], [0.01304594488, 138.0]]
  # L* = (l_a, l_b) per axis: observer polynomial s^2 + l_a s + l_b; x0.5, x1, x2 of its
  # natural frequency.
  aadrc.l_star_ab: [[20.0, 350.0], [40.0, 1400.0], [80.0, 5600.0]]
  aadrc.l1: [0.05, 0.1, 0.2]
  aadrc.window_s: [0.1, 0.25, 0.5]
