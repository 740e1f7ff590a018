# pivot errormap -> pivot calibrate, end to end: the experiment of
# programs/errormap/setup.yaml on a machine whose sphere stand sags 8 um at
# B = +-90 (machine.yaml), probe noise 0.5 um. Run
#   pivot errormap programs/calibration/errormap_sag/setup.yaml --probe-sphere out/sag
#   pivot calibrate out/sag/probe_sphere_rtcp.csv --machine programs/calibration/errormap_sag/machine.yaml --json out/sag.json
# calibrate should add load.sag ~ 8 um and find the true pivots.
machine: machine.yaml        # bc-trunnion + an 8 um stand sag at B = +-90
programs: ../../errormap     # the error-map programs of programs/errormap

true_pivots_mm:              # the virtual machine: true rotary axis lines, all axes at 0
  B: [-300.000, -200.000, -450.000]        # along +Y
  C: [-299.996, -200.006, -450.000]        # along +Z at B = 0

stored_before:               # the controller before the test
  p1970x_mm:                 # per-axis pivots (P1970x page) = true + (2, 0, -3) um and + (-1, 2, 0) um
    B: [-299.998, -200.000, -450.003]
    C: [-299.997, -200.004, -450.000]
  g54_mm: [-299.988, -200.004, -450.003]   # (P1970x C x + 9 um, P1970x C y, P1970x B z)

test_change:                 # what the experiment did to the stored values
  inflate_mm: 0.250          # every stored pivot coordinate, P1970x and G54
  g54_extra_mm: [0, 0.057, 0]              # G54 Y only

probe:
  tool: 1                    # T1 / H1 in the programs
  length_mm: 150.0           # gauge point -> stylus ball centre (H1 is set to it)
  ball_radius_mm: 3.0
  pretravel_um: 10           # calibrated radius = 3 - 0.010 = 2.990 mm
  repeatability_um: 0.5      # the seed's probe: 0.2-1.3 um
  seed: 1
  feed_mm_per_min: 200

spheres:
  - name: S1                 # calibrated sphere on the C axis, 100 mm above the B pivot
    centre_mm: [-300.0, -200.0, -350.0]
    radius_mm: 12.7
