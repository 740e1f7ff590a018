; expect 4:11: error: PV0032 G51 takes P (the same magnification on every axis) or I J K (one per axis), not both
(G51 TAKES P OR I J K)
G21 G90
G51 X0 Y0 P2. I2.
M30
