# Tolerance spec of config/parts/plate_with_hole.stl (docs/inspect.md, "Tolerance spec").
units: mm
tolerance: {minus: 0.1, plus: 0.1}
holes:
  - name: bore
    centre: [30, 20, 5]      # on the axis, in the top face
    axis: [0, 0, 1]          # out of the material
    diameter: 10
    diameter_tolerance: {minus: 0.5, plus: 0.5}
    position_tolerance: 1.0
