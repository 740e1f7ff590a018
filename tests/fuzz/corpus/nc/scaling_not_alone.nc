; expect 4:5: error: PV0032 G51 is commanded in a block of its own, not with G28
(G51 IN A BLOCK OF ITS OWN)
G21 G90
G51 G28 X0 P2.
M30
