# The paper preset with a slow observer, L* = [20, 350] (half the paper's natural frequency),
# and the shortest least-squares window, nu = 0.1 s: the 12 points of the old 108-point
# aadrc-gains grid (at 7e09ff3) that ended with "the plant integration diverges" before the
# plant took sub-steps on its stiff terms (docs/sim.md 2.5, issue 18). They run to the end
# now; how well they track is the result.
#
#   .venv/bin/solartrack sweep config/sweeps/aadrc-slow-observer.yaml --out runs/aadrc-slow-observer
#   .venv/bin/solartrack sweep report runs/aadrc-slow-observer
#
# Results and run time on the build machine: docs/studies.md.
base:
  controller: aadrc
  case: disturbed
  start: "11:30"
  end: "12:30"
  settle: 300
error_bound_deg: 0.35
grid:
  aadrc.k_poles_rad_s: [[0.01304594488, 68.98695405512], [0.1, 68.98695405512],
                        [0.01304594488, 34.5], [0.01304594488, 138.0]]
  aadrc.l_star_ab: [[20.0, 350.0]]
  aadrc.l1: [0.05, 0.1, 0.2]
  aadrc.window_s: [0.1]
