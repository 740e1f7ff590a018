; expect 6:1: error: PV0032 an arc under scaling (G51) needs the same magnification on both axes of its plane (X x2, Y x1): an ellipse is not an arc
(AN ARC UNDER UNEQUAL SCALING IS AN ELLIPSE)
G21 G90 G17 G40
G51 X0 Y0 I2. J1.
G0 X10. Y0
G3 X0 Y10. I-10. F500.
M30
