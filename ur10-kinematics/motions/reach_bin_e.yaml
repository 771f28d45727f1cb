# Reach into the centre bin E of the Kiva shelf at its default placement
# (front face 1.6 m in front of base_link) and back out.
name: reach_bin_e
keyframes:
  - name: pre_e
    cartesian: [1.50, 0.0, 0.500, 0.0, 1.5707963267948966, 0.0]
    linear_velocity: 0.3
    angular_velocity: 0.8
  - name: in_e
    cartesian: [1.85, 0.0, 0.500, 0.0, 1.5707963267948966, 0.0]
    linear_velocity: 0.15
  - name: out_e
    cartesian: [1.50, 0.0, 0.500, 0.0, 1.5707963267948966, 0.0]
    linear_velocity: 0.15
