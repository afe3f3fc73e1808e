# The 8x8 vehicle, its MR dampers and the plant: a ROS 2 params file read by the plant node
# (--ros-args --params-file) and by the offline tools. SI units, as the key names say.
# Sources and choices: docs/model.md.
/**:
  ros__parameters:
    vehicle:
      sprung_mass_kg: 22000.0          # 23600 kg vehicle less 8 x 200 kg wheel stations
      pitch_inertia_kg_m2: 90000.0     # I_yy, Table I
      roll_inertia_kg_m2: 32000.0      # I_xx, Table I
      unsprung_mass_kg: 200.0          # Table I
      spring_stiffness_N_per_m: 156000.0  # Table I
      tyre_stiffness_N_per_m: 1286000.0   # not in the paper: calibrated, docs/model.md
      axle_positions_m: [2.388, 0.788, -1.312, -2.812]  # Table I, positive forward
      track_width_m: 2.4               # Table I
      suspension_travel_limit_m: 0.2   # not in the paper: assumed, docs/metrics.md
    damper:
      # bingham: the paper's damper; bouc_wen: hysteresis and a coil lag (Spencer et al.
      # 1997). The controllers invert the Bingham map below whichever model the plant runs.
      model: bingham
      time_constant_s: 0.001           # force lag of either model; the paper's
      current_max_A: 2.0
      damping_min_N_s_per_m: 1500.0    # Table I minimum damping
      damping_max_N_s_per_m: 44000.0   # Table I continuous-skyhook maximum
      yield_force_max_N: 0.0           # the paper's damper is purely viscous
      yield_velocity_m_per_s: 0.01
      coil_resistance_ohm: 5.0         # typical of large MR damper coils, docs/model.md
      # bouc_wen only: scaled to the Bingham map above, docs/model.md
      coil_time_constant_s: 0.015      # real MR dampers: 10-20 ms
      hysteretic_damping_min_N_s_per_m: 1225.0
      hysteretic_damping_max_N_s_per_m: 35750.0
      alpha_min_N_per_m: 50000.0       # yield force alpha z_y: 50 N at 0 A
      alpha_max_N_per_m: 1500000.0     # 1.5 kN at 2 A
      gamma_per_m2: 500000.0           # gamma = beta as Spencer's fit; z_y = 1 mm
      beta_per_m2: 500000.0
    plant:
      rate_hz: 1000.0
      substeps: 2                      # integrator steps per plant step; bouc_wen: 8, docs/model.md
      clock_period_steps: 10           # /clock every 10th step (100 Hz), docs/topics.md
