; expect 4:1: error: PV0032 G51.1 needs the axes to mirror with the position of the mirror axis (G51.1 X50.)
(G51.1 NEEDS THE AXES TO MIRROR)
G21 G90 G17 G40
G51.1
M30
