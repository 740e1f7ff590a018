; expect 4:1: error: PV0032 G51 needs the magnification: P (every axis) or I J K (per axis); No. 5411 is 0
(G51 WITHOUT P OR I J K, NO. 5411 = 0)
G21 G90
G51 X0 Y0
M30
