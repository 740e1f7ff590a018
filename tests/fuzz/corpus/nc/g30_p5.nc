; expect 4:5: error: PS0046 G30 P selects the 2nd, 3rd or 4th reference position (P2, P3, P4), not P5
(G30 HAS P2 P3 P4 ONLY)
G21 G90
G30 P5 Z0
M30
