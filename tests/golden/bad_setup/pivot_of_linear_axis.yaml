# expect 4:3: error: key 'true_pivots_mm' in the setup file: 'X' is not a rotary axis of machine 'bc-trunnion'
machine: ../../../machines/bc-trunnion.yaml
true_pivots_mm:
  X: [0, 0, 0]
probe: {length_mm: 150, ball_radius_mm: 3}
spheres:
  - {name: S1, centre_mm: [-300, -200, -350], radius_mm: 12.7}
