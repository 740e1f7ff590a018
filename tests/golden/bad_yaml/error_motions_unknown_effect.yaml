# expect 42:5: unknown key 'load_sag_mm' in true_geometry.error_motions (did you mean 'load_sag_um'? expected one of EA0B_urad, EC0B_urad, EA0C_urad, EB0C_urad, EXX_um_per_m, EYY_um_per_m, EZZ_um_per_m, EC0Y_urad, EB0Z_urad, EA0Z_urad, EBB_urad, ECC_urad, EXC_um, EYC_um, EZC_um, reversal_B_urad, reversal_C_urad, thermal_drift_um_per_h, load_sag_um)
name: bc-stand-sag
kind: table-table
tool_direction: [0, 0, 1]      # tool axis in the spindle frame, tip -> spindle
axes:                          # order = joint order = Fanuc controlled-axis order
  - name: X
    type: linear
    direction: [1, 0, 0]
    limits_mm: [-800, 800]     # travel ranges are typical, not from the paper
    rapid_mm_per_min: 40000
  - name: Y
    type: linear
    direction: [0, 1, 0]
    limits_mm: [-600, 600]
    rapid_mm_per_min: 40000
  - name: Z
    type: linear
    direction: [0, 0, 1]
    limits_mm: [-700, 0]
    rapid_mm_per_min: 40000
  - name: B                    # trunnion, rides on the machine base
    type: rotary
    direction: [0, 1, 0]       # about machine +Y (SCIENCE.md section 1)
    point_mm: [-300, -200, -450]   # B pivot: true = nominal (SCIENCE.md section 1)
    sense: 1
    limits_deg: [-120, 120]    # covers maps 2-4 at B = -90..+90
    rapid_deg_per_min: 9000    # 25 rpm, typical
    home_deg: 0
  - name: C                    # rotary table, rides on B
    type: rotary
    direction: [0, 0, 1]       # table normal, +Z at B = 0
    point_mm: [-300, -200, 0]  # nominal C line: the controller's belief, x and y
    sense: 1
    continuous: true           # C wraps; maps 1-3 sweep C = 0..345 deg
    rapid_deg_per_min: 18000   # 50 rpm, typical
    home_deg: 0
chains:
  tool: [X, Y, Z]              # machine base -> spindle
  table: [B, C]                # machine base -> B -> C -> table
true_geometry:
  error_motions:
    load_sag_mm: 8
