; expect 5:1: error: PS0011 cutting feed is zero: program F before G01/G02/G03
(G18 ARC USES X AND Z; A K-ONLY G02 IN G18 STILL NEEDS F)
G21 G90 G18
G00 X0 Z-10.
G02 X20. Z-10. K0 I10.
