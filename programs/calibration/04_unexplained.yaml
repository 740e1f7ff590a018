# Synthetic probe-sphere case 4: stand sag plus an effect outside every
# candidate family (a fifth-order radial motion of C, 3 um). Expected:
# load.sag added, "unexplained": true, and `where` pointing at the C sweeps.
machine: bc-trunnion
sphere_mm: [-180, -200, -350]
noise_um: 0.5
seed: 4
error_motions:
  load.sag: 6
unmodelled:
  order: 5
  amplitude_um: 3
