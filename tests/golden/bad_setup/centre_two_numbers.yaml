# expect 5:27: error: key 'centre_mm' in spheres, item 1: expected a list of 3 numbers, got a list of 2 items
machine: ../../../machines/bc-trunnion.yaml
probe: {length_mm: 150, ball_radius_mm: 3}
spheres:
  - {name: S1, centre_mm: [1, 2], radius_mm: 12.7}
