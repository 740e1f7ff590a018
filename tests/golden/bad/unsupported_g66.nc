; expect 4:1: error: PS0010 G66 is not available: pivot does not simulate it (see README)
(MODAL MACRO CALL G66 IS REAL FANUC BUT NOT SIMULATED)
G21 G90
G66 P9100 A1.
