# expect 4:7: key 'axes' in the machine file: expected a list of axes, got a map
name: bad
kind: other
axes: {X: linear}
chains: {tool: [X]}
