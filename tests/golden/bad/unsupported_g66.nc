; expect 4:1: error: PS0010 G51 is not available: pivot does not simulate it (see README)
(SCALING G51 IS REAL FANUC BUT NOT SIMULATED)
G21 G90
G51 X0 Y0 P2000
