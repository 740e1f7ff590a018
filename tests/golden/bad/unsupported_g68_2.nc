; expect 5:1: error: PS0010 G68.2 is not available: pivot does not simulate it (see README)
(MACHINE bc-trunnion)
(TILTED WORKING PLANE G68.2 IS NOT SIMULATED)
G21 G90
G68.2 X0 Y0 Z0 I0 J30. K0
