; expect 4:11: error: PV0032 G51 P cannot be negative; a mirror image by scaling needs I J K (I-1. J1.)
(G51 P CANNOT BE NEGATIVE)
G21 G90
G51 X0 Y0 P-2.
M30
