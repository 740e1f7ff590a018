# expect 12:5: unknown key 'limits_mm' in axis B (not used by a rotary axis; expected one of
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
    limits_mm: [-120, 120]
  - name: C
    type: rotary
    direction: [0, 0, 1]
    point_mm: [-300, -200, 0]
    continuous: true
chains:
  tool: [X, Y, Z]
  table: [B, C]
