; expect 6:1: error: PS0126 DO1 is already open (nested loops need different numbers)
(WHILE LOOPS NEST AT MOST 3 DEEP)
WHILE [1 EQ 1] DO1
WHILE [1 EQ 1] DO2
WHILE [1 EQ 1] DO3
WHILE [1 EQ 1] DO1
END1
END3
END2
END1
