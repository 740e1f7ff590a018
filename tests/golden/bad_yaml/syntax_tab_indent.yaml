# expect 4:1: YAML syntax error
name: bad
kind: three-axis
	- x
