# Synthetic probe-sphere case 3: a tilted C axis and a once- and twice-per-
# revolution angular positioning error of C (worm wheel / encoder
# eccentricity). Expected: EA0C, EB0C and ECC added.
machine: bc-trunnion
sphere_mm: [-180, -200, -350]
noise_um: 0.5
seed: 3
error_motions:
  EA0C: 20                 # urad
  EB0C: -15                # urad
  ECC: [30, -20, 10, 8]    # urad: cos c, sin c, cos 2c, sin 2c
