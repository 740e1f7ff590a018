; expect 4:8: error: PS0030 G10 L2 P 7 out of range 0..6
(G10 L2 HAS P0 TO P6 [EXTERNAL, G54-G59])
G21 G90
G10 L2 P7 X0
