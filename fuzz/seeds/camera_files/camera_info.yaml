image_width: 640
image_height: 480
camera_name: upper
camera_matrix:
  rows: 3
  cols: 3
  data:
  - 615.0
  - 0.0
  - 320.5
  - 0.0
  - 616.0
  - 239.0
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
  - 615.0
  - 0.0
  - 320.5
  - 0.0
  - 0.0
  - 616.0
  - 239.0
  - 0.0
  - 0.0
  - 0.0
  - 1.0
  - 0.0
