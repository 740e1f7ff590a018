; expect 6:1: error: PS0044 G30 is not allowed in canned cycle mode (G81); cancel it with G80 first
(G30 IN CANNED CYCLE MODE)
G21 G90 G17 G80
G0 X0 Y0 Z-20.
G81 X10. Y0 Z-40. R-30. F100.
G30 Z0
M30
