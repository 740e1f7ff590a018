# Synthetic probe-sphere case 2: the three effects the seed paper blames for
# its ~10 um of scatter (SCIENCE.md section 1): the sphere stand bending at
# B = +-90, temperature drift, and play in the C bearing (lost motion).
# Expected: load.sag, thermal.drift and reversal.C added with these values.
machine: bc-trunnion
sphere_mm: [-180, -200, -350]
noise_um: 0.5
seed: 2
error_motions:
  load.sag: 8              # um at B = +-90
  thermal.drift: [2, -1, 4]   # um/h, table point relative to the tool
  reversal.C: 30           # urad: error approached from + minus from -
