# expect 4:7: key 'axes' in the machine file: expected 1 to 8 axes, got 0
name: bad
kind: other
axes: []
chains: {tool: []}
