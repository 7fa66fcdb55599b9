# The main job of `make demo` (scripts/demo.sh): the paper's scenario (config/paper.yaml)
# across solar noon, where the azimuth turns fastest and gravity on the elevation axis peaks.
# The live graph runs the adaptive ADRC's service preset in the disturbed case over this window;
# the offline engine runs both AADRC presets (aadrc is the paper's) and the three baselines in
# both cases over the same window, logged at 10 Hz.
simulate:
  controller: [aadrc, "aadrc:service", assc, ladrc, pid]
  case: [undisturbed, disturbed]
  start: "11:59"
  end: "12:01"
  algorithm: cooper
  night: follow
  sensor: encoder
  seed: 0
  log_rate: 10
  topic_rates: {}
  settle: 60
  warmup: 0
