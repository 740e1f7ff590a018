# expect 2:10: error: machine file 'tests/golden/bad_setup/nothere.yaml' does not load (errors follow)
machine: nothere.yaml
probe: {length_mm: 150, ball_radius_mm: 3}
spheres:
  - {name: S1, centre_mm: [-300, -200, -350], radius_mm: 12.7}
