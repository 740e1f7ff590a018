; expect 5:1: error: PS0010 G43.4 is not available: pivot does not simulate it (see README)
(MACHINE bc-trunnion)
(TCP G43.4 IS REAL FANUC BUT NOT SIMULATED)
G21 G90
G43.4 H1 Z100.
