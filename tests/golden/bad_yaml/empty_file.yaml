# expect 1:1: empty machine file
