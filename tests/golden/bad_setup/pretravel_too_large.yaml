# expect 3:8: error: probe: pretravel must be smaller than the ball radius
machine: ../../../machines/bc-trunnion.yaml
probe: {length_mm: 150, ball_radius_mm: 3, pretravel_um: 5000}
spheres:
  - {name: S1, centre_mm: [-300, -200, -350], radius_mm: 12.7}
