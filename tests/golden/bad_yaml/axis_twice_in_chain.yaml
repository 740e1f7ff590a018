# expect 19:19: chains.tool: axis X is listed twice
name: bad
kind: table-table
axes:
  - {name: X, type: linear, direction: [1, 0, 0]}
  - {name: Y, type: linear, direction: [0, 1, 0]}
  - {name: Z, type: linear, direction: [0, 0, 1]}
  - name: B
    type: rotary
    direction: [0, 1, 0]
    point_mm: [-300, -200, -450]
    limits_deg: [-120, 120]
  - name: C
    type: rotary
    direction: [0, 0, 1]
    point_mm: [-300, -200, 0]
    continuous: true
chains:
  tool: [X, Y, Z, X]
  table: [B, C]
