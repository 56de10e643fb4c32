# Default parameters of headneck_ros, in the ROS 2 layout: read by the simulator node
# (ros2 run headneck_ros simulator --ros-args --params-file config/headneck.yaml) and by the
# headneck command (--params FILE). Units SI, angles in radians. Sources: README, "Parameters".
simulator:
  ros__parameters:
    model:
      head_mass: 4.0            # m_H, kg (paper Table 1)
      neck_mass: 1.2            # m_N, kg (Table 1)
      body_mass: 100.0          # m_B, kg (Table 1)
      neck_length: 0.12         # L, m (Table 1)
      head_com_offset: 0.06     # h, m, head-neck joint to head COM (Table 1)
      head_inertia: 0.025       # H_zz, kg m^2 (Table 1)
      neck_inertia: 0.003       # N_zz, kg m^2 (Table 1)
      gravity: 9.81             # g, m/s^2
      torso_axis_angle: 0.0     # alpha, rad: direction of the torso translation chi
      stiffness: [20.0, 5.0, 0.0]       # K: neck, head (N m/rad), torso (N/m), paper eq. 18
      damping: [0.6, 0.3, 0.0]          # D: neck, head (N m s/rad), torso (N s/m), eq. 18
      rest_position: [0.0, 0.0, 0.0]    # q_0: rad, rad, m
      active_stiffness: [20.0, 10.0]    # added K of neck, head joints at activation 1, N m/rad
      active_damping: [1.0, 0.5]        # added D of neck, head joints at activation 1, N m s/rad
      head_load_mass: 0.0       # m_L, kg, load carried on the head (DESIGN.md section 2)
      head_load_offset: 0.15    # d_L, m along the head axis from the head-neck joint
      # Range-of-motion stops of neck, head: -a [exp(b (q - q_max)) - exp(b (q_min - q))]
      rom_min: [-0.75, -0.56]   # q_min, rad: extension limits (README "Range of motion")
      rom_max: [0.70, 0.26]     # q_max, rad: flexion limits
      rom_moment: [1.0, 1.0]    # a, N m (0 switches a stop off)
      rom_rate: [30.0, 30.0]    # b, 1/rad
      variant: full             # full | published (paper eqs. 35-44, corrected)
    initial:
      position: [0.0, 0.0, 0.0]   # xi, psi (rad), chi (m)
      velocity: [0.0, 0.0, 0.0]   # rad/s, rad/s, m/s
    solver:
      method: dtm               # dtm | rk4 (the simulator node); scipy for headneck simulate
      tolerance: 1.0e-12        # DTM order N = ceil(-ln(tol)/2 + 1) and step (Jorba & Zou 2005)
      rk4_step: 0.0001          # s, fixed RK4 step and RK4 fallback step
      min_step: 1.0e-09         # s, a DTM step estimate below this falls back to RK4
      max_step: 0.05            # s, longest DTM step
      max_steps: 10000000
