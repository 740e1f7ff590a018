# Synthetic probe-sphere case 1: the BC trunnion as machines/bc-trunnion.yaml
# describes it (true C line at dx0c = +4 um, dy0c = -6 um), no other effect.
# Expected: no effect added, EX0C = +4, EY0C = -6 um, residual at the noise.
#   pivot probe-synth programs/calibration/01_pivots_only.yaml -o programs/calibration/01_pivots_only.csv
#   pivot calibrate programs/calibration/01_pivots_only.csv --json out/01.json --plots out/01
machine: bc-trunnion
sphere_mm: [-180, -200, -350]   # table frame: 120 mm off the C axis, 100 mm above the B pivot
noise_um: 0.5                   # probe repeatability, 1 sigma per coordinate
seed: 1
schedule:
  c_sweep_b_deg: [0, 90, -90, 45, -45]   # C 0..345 step 15 at each B, up and down
  c_step_deg: 15
  b_sweep_c_deg: [0, 90, 180, 270]       # B -90..90 step 15 at each C, up and down
  b_range_deg: [-90, 90]
  b_step_deg: 15
  both_directions: true
  home_between: true                     # B0 C0 before, between and after the sweeps
  seconds_per_point: 20
