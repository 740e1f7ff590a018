; expect 5:7: error: PV0032 G51.1 mirrors linear axes only; B is a rotary axis
(MACHINE bc-trunnion)
(G51.1 MIRRORS LINEAR AXES ONLY)
G21 G90 G54
G51.1 B0
M30
