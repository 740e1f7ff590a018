# expect 5:58: error: key 'radius_mm' in spheres, item 1: expected a number > 0, got '-1'
machine: ../../../machines/bc-trunnion.yaml
probe: {length_mm: 150, ball_radius_mm: 3}
spheres:
  - {name: S1, centre_mm: [-300, -200, -350], radius_mm: -1}
