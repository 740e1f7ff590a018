; expect 6:1: error: PV0032 mirror image, scaling and polar coordinates cannot change under cutter compensation (G41/G42); program G40 first
(G51.1 UNDER G41)
G21 G90 G17 G40
G10 L12 P1 R5.
G41 D1 G1 X10. Y0 F500.
G51.1 X0
M30
