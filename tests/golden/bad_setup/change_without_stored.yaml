# expect 3:1: error: key 'test_change' needs stored_before (the values it changes)
machine: ../../../machines/bc-trunnion.yaml
test_change: {inflate_mm: 0.25}
probe: {length_mm: 150, ball_radius_mm: 3}
spheres:
  - {name: S1, centre_mm: [-300, -200, -350], radius_mm: 12.7}
