; expect 6:1: error: PV0032 mirror image, scaling and polar coordinates cannot change in canned cycle mode (G81); program G80 first
(SCALING CANNOT CHANGE IN A CANNED CYCLE)
G21 G90 G17 G80
G0 X0 Y0 Z-20.
G81 X10. Y0 Z-40. R-30. F100.
G51 X0 Y0 P2.
M30
