# LineMatch rig calibration. Frames: rig origin at the baseline midpoint, x towards
# the right camera, y down, z towards the object. Units: pixels, metres, micrometres.
# Device fields follow OpenCV / ROS camera_info YAML; rig_from_camera maps device
# coordinates to the rig frame.
optics:
  pixel_pitch_um: 14.52
  focal_length_mm: 8.0
  f_number: 5.6
  focus_distance_m: 0.7
  exposure_ms: 16.6
  wavelength_nm: 550.0
left:
  camera_name: left
  image_width: 332
  image_height: 262
  camera_matrix:
    rows: 3
    cols: 3
    data:
    - 550.9641873278237
    - 0.0
    - 165.5
    - 0.0
    - 550.9641873278237
    - 130.5
    - 0.0
    - 0.0
    - 1.0
  distortion_model: plumb_bob
  distortion_coefficients:
    rows: 1
    cols: 5
    data:
    - -0.045
    - 0.08
    - 0.0002
    - -0.0001
    - 0.0
  rectification_matrix:
    rows: 3
    cols: 3
    data:
    - 1.0
    - 0.0
    - 0.0
    - 0.0
    - 1.0
    - 0.0
    - 0.0
    - 0.0
    - 1.0
  projection_matrix:
    rows: 3
    cols: 4
    data:
    - 550.9641873278237
    - 0.0
    - 165.5
    - 0.0
    - 0.0
    - 550.9641873278237
    - 130.5
    - 0.0
    - 0.0
    - 0.0
    - 1.0
    - 0.0
  rig_from_camera:
    rotation:
      rows: 3
      cols: 3
      data:
      - 0.9778024140774094
      - 0.0
      - 0.20952908873087348
      - 0.0
      - 0.9999999999999999
      - 0.0
      - -0.20952908873087348
      - 0.0
      - 0.9778024140774094
    translation_m:
    - -0.15
    - 0.0
    - 0.0
right:
  camera_name: right
  image_width: 332
  image_height: 262
  camera_matrix:
    rows: 3
    cols: 3
    data:
    - 550.9641873278237
    - 0.0
    - 165.5
    - 0.0
    - 550.9641873278237
    - 130.5
    - 0.0
    - 0.0
    - 1.0
  distortion_model: plumb_bob
  distortion_coefficients:
    rows: 1
    cols: 5
    data:
    - -0.05
    - 0.09
    - -0.0001
    - 0.0002
    - 0.0
  rectification_matrix:
    rows: 3
    cols: 3
    data:
    - 1.0
    - 0.0
    - 0.0
    - 0.0
    - 1.0
    - 0.0
    - 0.0
    - 0.0
    - 1.0
  projection_matrix:
    rows: 3
    cols: 4
    data:
    - 550.9641873278237
    - 0.0
    - 165.5
    - 0.0
    - 0.0
    - 550.9641873278237
    - 130.5
    - 0.0
    - 0.0
    - 0.0
    - 1.0
    - 0.0
  rig_from_camera:
    rotation:
      rows: 3
      cols: 3
      data:
      - 0.9778024140774094
      - 0.0
      - -0.20952908873087348
      - 0.0
      - 0.9999999999999999
      - 0.0
      - 0.20952908873087348
      - 0.0
      - 0.9778024140774094
    translation_m:
    - 0.15
    - 0.0
    - 0.0
projector:
  camera_name: projector
  image_width: 320
  image_height: 180
  camera_matrix:
    rows: 3
    cols: 3
    data:
    - 400.0
    - 0.0
    - 159.5
    - 0.0
    - 400.0
    - 89.5
    - 0.0
    - 0.0
    - 1.0
  distortion_model: plumb_bob
  distortion_coefficients:
    rows: 1
    cols: 5
    data:
    - 0.0
    - 0.0
    - 0.0
    - 0.0
    - 0.0
  rectification_matrix:
    rows: 3
    cols: 3
    data:
    - 1.0
    - 0.0
    - 0.0
    - 0.0
    - 1.0
    - 0.0
    - 0.0
    - 0.0
    - 1.0
  projection_matrix:
    rows: 3
    cols: 4
    data:
    - 400.0
    - 0.0
    - 159.5
    - 0.0
    - 0.0
    - 400.0
    - 89.5
    - 0.0
    - 0.0
    - 0.0
    - 1.0
    - 0.0
  rig_from_camera:
    rotation:
      rows: 3
      cols: 3
      data:
      - 1.0
      - 0.0
      - 0.0
      - 0.0
      - 1.0
      - 0.0
      - 0.0
      - 0.0
      - 1.0
    translation_m:
    - 0.0
    - 0.0
    - 0.0
