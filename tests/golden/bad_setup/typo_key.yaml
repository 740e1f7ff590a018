# expect 3:1: error: unknown key 'probee' in the setup file (did you mean 'probe'? expected one of machine, true_pivots_mm, stored_before, test_change, probe, spheres, programs)
machine: ../../../machines/bc-trunnion.yaml
probee: 1
probe: {length_mm: 150, ball_radius_mm: 3}
spheres:
  - {name: S1, centre_mm: [-300, -200, -350], radius_mm: 12.7}
