; expect 7:1: error: PS5421 a five-axis mode cannot start while mirror image (G51.1), scaling (G51) or polar coordinates (G16) are on; cancel them with G50.1 / G50 / G15 first
(MACHINE bc-trunnion)
(A FIVE-AXIS MODE CANNOT START UNDER A MIRROR)
G21 G90 G54
G10 L10 P1 R100.
G51.1 X0
G43.4 H1
M30
