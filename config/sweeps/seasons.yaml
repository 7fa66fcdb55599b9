# Does the paper's ranking hold across the year? The four controllers of Palomino-Resendiz et
# al. (Mathematics 9 (2021) 2871, doi:10.3390/math9222871) at the paper's site (19.12 N,
# 99.12 W, Cooper's sun path, the paper's plant and encoders) on the 15th of each month of 2021,
# sunrise to sunset, with and without the Chen load: 4 x 12 x 2 = 96 controller-days.
#
#   .venv/bin/solartrack sweep config/sweeps/seasons.yaml --out runs/seasons --workers 2
#   .venv/bin/solartrack sweep report runs/seasons
#
# Results and run time on the build machine: docs/studies.md.
base:
  config: config/paper.yaml   # the paper's scenario; its controller and case lists are axes
  window: sunrise-sunset      # Cooper's geometric sunrise to sunset at the site, each day
  night: follow               # the paper's policy (the window has no night anyway)
  settle: 300
error_bound_deg: 0.5          # report: best configuration = least energy within this bound
grid:
  #             Jan Feb Mar Apr  May  Jun  Jul  Aug  Sep  Oct  Nov  Dec   (the 15th)
  day_of_year: [15, 46, 74, 105, 135, 166, 196, 227, 258, 288, 319, 349]
