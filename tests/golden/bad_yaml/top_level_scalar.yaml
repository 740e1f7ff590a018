# expect 2:1: expected a map with keys name, kind, axes
just a string
