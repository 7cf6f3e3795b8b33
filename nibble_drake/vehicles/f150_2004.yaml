# 2004 Ford F-150 4x4 SuperCrew, front corner: the built-in vehicle of nibble_drake.
#
# SI units throughout (m, kg, s, N, rad). Every value carries its source:
# "T3.2" = thesis Table 3.2, "eq. 5.6" = thesis equation, etc. (thesis text in
# ../shared/reference/thesis.txt, tables cleaned in parameters.md). Where the
# thesis is ambiguous (marked ? in parameters.md) the reading chosen is stated
# with its reason; docs/decisions.md holds the longer story.
name: 2004 Ford F-150 4x4 SuperCrew

tire:
  # Integration tire, Model 5, P275/65R18 (Table 3.2, Dillinger's GA-identified set).
  ring_mass: 6.96            # kg, m_T, T3.2
  rolling_radius: 0.38195    # m, R, T3.2 (effective rolling radius)
  # Not tabulated for Model 5. Table 3.1 gives I_T = 0.728 m_T R^2 for its ring;
  # the same radius-of-gyration ratio on Table 3.2 gives 0.728*6.96*0.38195^2.
  ring_inertia: 0.739        # kg m^2, derived (see comment)
  hub_mass: 9.07             # kg, m_H, T3.2
  rim_radius: 0.2286         # m, R_H, T3.2 (9 in; wheel weights sit here)
  # Not tabulated for Model 5. Table 3.1 gives I_H = m_H R_H^2 (ratio 1.00);
  # kept: 9.07*0.2286^2.
  hub_inertia: 0.474         # kg m^2, derived (see comment)
  tangential:                # T3.2 k_x, c_vx, k_1x, c_1x, k_2x, c_2x (eq. 3.52-3.56)
    k: 264964.3334           # N/m
    c_v: 6670.7504           # N s/m
    k1: 91588.8701           # N/m
    c1: 24375.5594           # N s/m
    k2: 286308.7431          # N/m
    c2: 7749.2858            # N s/m
  radial:                    # T3.2 k_z, c_vz, k_1z, c_1z, k_2z, c_2z
    k: 346079.9999           # N/m
    c_v: 9995.0665           # N s/m
    k1: 288399.9994          # N/m
    c1: 59044.2743           # N s/m
    k2: 288399.9989          # N/m
    c2: 57455.4296           # N s/m
  torsional:                 # T3.2 k_theta, c_vtheta, k_1theta, c_1theta, k_2theta, c_2theta
    k: 4045.7399             # N m/rad
    c_v: 10000.0             # N m s/rad
    k1: 3174.4106            # N m/rad
    c1: 547.1429             # N m s/rad
    k2: 2199.8953            # N m/rad
    c2: 693.4091             # N m s/rad
  contact_stiffness: 108593.1966   # N/m, k_T, T3.2
  contact_damping: 624.8562        # N s/m, c_T, T3.2
  # Not tabulated for the P275/65R18 (T3.1's k_s = 15000 N/rad is a literature
  # value for a passenger tire). Light-truck tires of this size run a cornering
  # coefficient near 0.17 /deg at rated load; at the ~7 kN corner load that is
  # ~1200 N/deg = 68755 N/rad. The suspension issue may revise it.
  cornering_stiffness: 68755.0     # N/rad, public-figure estimate (see comment)
  aligning_stiffness: 0.0          # N m/rad, not modelled by the thesis (F_y only)
  relaxation_length: 0.0           # m, thesis uses a steady F_y = C_alpha psi; > 0: first-order lag
                                   # (sigma/V) dF_y/dt + F_y = -C_alpha (psi + v_cp/V), one state per wheel
  # Inflation pressure (issue 29). The thesis names no pressure (App. D: "The tire pressure
  # of each wheel was measured and adjusted as necessary"); the values above are read as
  # those at the 2004-era F-150's placard pressure for its P-metric tires, 35 psi cold.
  reference_pressure: 241316.5     # Pa, 35 psi (placard figure; docs/decisions.md)
  inflation_pressure:              # Pa, each front tire's cold pressure (the run's, not the truck's)
    left: 241316.5                 # Pa, at the reference: the published tire
    right: 241316.5                # Pa, at the reference: the published tire
  # What pressure changes, dpi = (p - p0)/p0 (docs/decisions.md "Inflation pressure"):
  # MF 6.1/6.2 pressure terms; coefficients of the MF-Tyre 6.1 example passenger-car tire
  # (Pacejka, Tire and Vehicle Dynamics, 3rd ed., App. 3), not fitted to the P275/65R18.
  pressure_law:
    pfz1: 0.7098                   # -, Cz = Cz0 (1 + PFZ1 dpi): radial sidewall + contact k
    pcfx3: 0.7098                  # -, tangential/torsional sidewall k (1 + PCFX3 dpi); PFZ1's value assumed
    pcfy3: 0.7098                  # -, lateral carcass C_y (1 + PCFY3 dpi), sigma = K_ya/C_y; PFZ1's value assumed
    ppy1: -0.6255                  # -, K_ya (1 + PPY1 dpi) (MF 6.1)
    ppy2: -0.06523                 # -, K_ya peak load (1 + PPY2 dpi) (MF 6.1)
    pky2: 1.715                    # -, K_ya peak load / Fz0 (MF 6.1 PKY2)
    pky4: 2.0005                   # -, K_ya(Fz) curvature (MF 6.1 PKY4)
    breff: 8.386                   # -, effective rolling radius (MF-Swift BREFF)
    dreff: 0.25826                 # -, (MF-Swift DREFF)
    freff: 0.07394                 # -, (MF-Swift FREFF)
  literature:                # Table 3.1, literature values (tire Models 1-4)
    ring_mass: 7.57                # kg, m_T
    ring_radius: 0.272             # m, R
    ring_inertia: 0.408            # kg m^2, I_T
    hub_mass: 7.5                  # kg, m_H
    hub_radius: 0.165              # m, R_H
    hub_inertia: 0.204             # kg m^2, I_H
    sidewall_stiffness: 1910000.0  # N/m, k
    sidewall_angular_stiffness: 35300.0  # N m/rad, k_theta
    contact_stiffness: 800000.0    # N/m, k_T
    sidewall_damping: 191000.0     # N s/m, c
    sidewall_angular_damping: 3530.0     # N m s/rad, c_theta
    contact_damping: 80000.0       # N s/m, c_T
    camber_stiffness: 11460.0      # N/rad, k_c
    lateral_slip_stiffness: 15000.0      # N/rad, k_s
    spindle_length: 0.2            # m, R_s

suspension:
  geometry:                  # Table 4.1 (mm there), each point in the thesis's frame
    lca_ball_joint: [-0.065, 0.412, 0.0]      # LA frame, LCA_OBJ
    uca_ball_joint: [-0.068, 0.193, 0.0]      # UA frame, UA_xyz
    lca_cg: [-0.015, 0.314, 0.096]            # LA frame
    uca_cg: [-0.046, 0.074, 0.030]            # UA frame
    knuckle_upper_joint: [0.0, 0.0, 0.484]    # SP frame, SP_uj
    knuckle_tie_rod_joint: [0.131, 0.052, 0.093]  # SP frame, SP_tr
    tie_rod_inner_joint: [0.077, 0.088, 0.110]    # global, TR
    strut_chassis_mount: [-0.057, 0.137, 0.504]   # global, CH_mnt
    strut_lca_mount: [-0.020, 0.268, 0.023]   # LA frame, Susp_mnt
    knuckle_cg: [0.003, 0.025, 0.190]         # SP frame, SP_CG
    wheel_centre: [0.0, 0.061, 0.116]         # SP frame, Wf
    ua_origin: [-0.051, 0.099, 0.434]         # global (w.r.t. LA origin)
  uca_mass: 3.4              # kg, M_UA, T4.2
  lca_mass: 8.3              # kg, M_LA, T4.2
  knuckle_mass: 21.8         # kg, M_SP, T4.2
  wheel_assembly_mass: 52.0  # kg, M_T, T4.2 (tire + wheel)
  uca_inertia_xx: 0.01       # kg m^2, I_uca_xx, T4.2
  lca_inertia_xx: 0.0974     # kg m^2, I_lca_xx, T4.2
  # T4.2 prints "Ixx, Iyy, Ixz, Ixy, Izz, Iyz = 0.09, 0.15, 3.4e-3, 0.012, 0.09,
  # 4.6e-3" with the column order scrambled. Read as the three moments 0.09,
  # 0.15, 0.09 and the three (smaller) products 0.012, 3.4e-3, 4.6e-3: the only
  # reading where the diagonal dominates (a positive-definite tensor whose
  # moments obey the triangle inequality). Stored [Ixx, Iyy, Izz, Ixy, Ixz, Iyz].
  knuckle_inertia: [0.09, 0.15, 0.09, 0.012, 0.0034, 0.0046]  # kg m^2
  kingpin_inertia: 1.2       # kg m^2, I_t, T4.2 (tire/wheel about the kingpin)
  spring_stiffness: 43300.0  # N/m, K_sp, T4.2
  damper_coefficient: 2565.0 # N s/m, C_sp, T4.2
  uca_bushing_axial_stiffness: 303000.0   # N/m, K_uca, T4.2
  # Printed "497500 N/mm": read as N/m, consistent with K_uca = 303000 N/m and
  # with the ~30x radial/axial ratio of ch. 4 (N/mm would make it 1600x K_uca).
  lca_bushing_axial_stiffness: 497500.0   # N/m, K_lca, T4.2 (N/mm read as N/m)
  uca_bushing_axial_damping: 4560.0       # N s/m, C_uca, T4.2
  lca_bushing_axial_damping: 9015.0       # N s/m, C_lca, T4.2
  bushing_radial_to_axial_ratio: 30.0     # -, ch. 4 ("about 30 times stiffer radially")
  # The thesis models only the axial slide (App. C); issue 5 asks for the radial
  # compliance too: stiffness and damping = ratio x axial (same loss factor).
  radial_bushing_compliance: true         # -, issue 5 (thesis: false, axial only)
  tie_rod_stiffness: 650000.0  # N/m, K_tr, T4.2 (~700000 in other literature)
  # Not tabulated: a light structural damping of a steel rod (zeta ~ 1% of the
  # tie-rod/knuckle toe mode). The suspension issue may revise it.
  tie_rod_damping: 100.0       # N s/m, assumed (see comment)
  # T4.2 lists 0.3482 m. The design-position joint distance (SP not rotated) is
  # 0.3765 m; the suspension issue solves the curb geometry and records the
  # value that leaves the tie rod at its documented preload.
  tie_rod_free_length: 0.3482  # m, T4.2 (to be checked at curb)
  # Loop closure at the upper ball joint by a bushing (drake-idioms.md s.1):
  # stiff enough to keep the gap < 0.1 mm and the penalty modes > 150 Hz.
  ball_joint_stiffness: 20000000.0  # N/m, numerical (loop closure)
  ball_joint_damping: 2000.0        # N s/m, numerical (loop closure)
  # Not given by the thesis. 2004 F-150 SuperCrew 4x4 curb weight ~5,500 lb
  # with ~57% on the front axle: ~3,130 lb front, ~1,565 lb = 6.96 kN per
  # front tire (public specifications of the 5.4 L SuperCrew 4x4).
  corner_load: 6960.0          # N, public-figure estimate (see comment)
  wheel_travel_range: 0.05     # m, +-50 mm for kinematic reports (issue 5)
  # Curb ride height: the thesis gives no arm angles (its T4.1 ball joints are
  # 453.5 mm apart at zero angles, not 484). Chosen where the zero-toe tie-rod
  # joint distance equals the T4.2 free length 0.3482 m (thesis: toe 0 at curb
  # with only a few-lbf tie-rod bias); docs/decisions.md "Suspension".
  curb_lca_angle: -0.0539      # rad, derived (tie-rod rule, see comment)
  # Not in the thesis: half the 2004 F-150 front track (~1.70 m, public spec)
  # minus the curb wheel-centre offset 0.44 m from the lower-arm pivot axis.
  corner_lateral_offset: 0.41  # m, assumed (see comment); geometry-only

steering:
  # T5.1 lists M_r = 60 kg "with axle" under K&C and 5.38 kg under "other
  # sources". 60 kg is a K&C rig's moving mass with the axle attached; the rack
  # with its tie rods is 5.38 kg. Chosen: 5.38 kg.
  rack_mass: 5.38              # kg, M_r, T5.1 (other sources)
  housing_mass: 7.67           # kg, M_h, T5.1
  housing_stiffness: 66200000.0  # N/m, K_h, T5.1
  # Printed "0.6 N-sec/rad" for a translational bushing: read as 0.6 N s/m
  # (negligible either way beside C_d).
  housing_damping: 0.6         # N s/m, C_h, T5.1 (units read as N s/m)
  sw_inertia: 0.06             # kg m^2, I_sw, T5.1
  pinion_inertia: 1.0e-05      # kg m^2, I_p, T5.1
  pinion_radius: 0.007957      # m, r_p, T5.1 K&C (2 pi r_p = 50.0 mm = R_t)
  rack_travel_per_rev: 0.05    # m, R_t, T5.1 K&C
  # T5.1: 88.42 (K&C) or 2 (ADAMS). Chosen 2: a column-mount bushing holds the
  # wheel's rotation only weakly (88 N m/rad would need 88 N m to hold the wheel
  # 1 rad off centre), and with 2 the thesis's own check holds: eq. 5.7 treats the
  # wheel as alone on k_mesh2, which is exact only if the other wheel stiffness is
  # small (K_b2 + K_mesh r_p^2 = 4.6 N m/rad; with 88.42 the 15 lbf peak is 15.4 Hz).
  column_mount_stiffness: 2.0    # N m/rad, K_b2, T5.1 ADAMS (see comment)
  # T5.1 K&C 0.89 / ADAMS 0.64 are equivalent viscous values of the column with its
  # friction. With the friction explicit only a residual viscous part remains:
  # fitted with the iwan element by `nibble-drake steering-identify` (seed 3).
  column_bearing_damping: 0.3143 # N m s/rad, C_b2, fitted (see comment)
  hydraulic_damping: 2000.0    # N s/m, C_d, T5.1 K&C
  # Scrambled rows K_mesh2 / K_tbar / B (T5.1). Reading: K_mesh2 is the
  # "variable" eq. 5.7 stiffness (no fixed value), K_tbar = 203.4 (K&C) / 640
  # (ADAMS), B = 108.28 (K&C) / 71.2 (ADAMS) / 3.67 (other). The thesis's checks
  # cannot tell the readings apart: the wheel mode sees K_tbar only in series with
  # the rack path (2.6 N m/rad), so any of 3.67-640 moves the 15 lbf resonance by
  # < 0.05 Hz (fig. 7.10: "torsion bar +-20%: weak" holds for all). K&C column kept,
  # like the other K&C values. docs/decisions.md, Steering, has the alternatives.
  torsion_bar_stiffness: 203.4 # N m/rad, K_tbar, T5.1 K&C (reading, see comment)
  assist_rate: 108.28          # N/rad, B, T5.1 K&C (printed N m/rad; thesis signs kept)
  column_damping: 0.2          # N m s/rad, C_sc, T5.1 other sources
  torsion_bar_damping: 0.08    # N m s/rad, C_tbar, T5.1 other sources
  # The corner model holds the rack's far end by this spring (the quarter-car
  # case); 0 = free. The front-axle model uses the second tie rod instead.
  other_side_stiffness: 0.0    # N/m, modelling choice

friction:
  model: iwan                  # default: the physical pre-sliding element
  thesis:
    rack_housing_stiffness: 40671.0   # N/m, K_mesh, T5.1
    rack_housing_breakaway: 44.48     # N, f_r, T5.1 (10 lbf)
    rack_pinion_breakaway: 0.452      # N m, f_sc, T5.1
    # Eq. 5.7 says the element "behaves as if part of a linear system"; with f_sc
    # applied it slips at the thesis's own 15 lbf check (the wheel torque ~F_TR r_p
    # = 0.53 N m exceeds 0.452 N m even statically), so by default it is not applied
    # (docs/decisions.md, Steering). true applies it (smoothed slider).
    apply_rack_pinion_breakaway: false
    empirical_f0_hz: 21.286           # Hz, eq. 5.6
    empirical_decay_per_lbf: 0.0281   # 1/lbf, eq. 5.6
    # F_TR for eq. 5.6/5.7: "estimator" = running first-harmonic amplitude of the
    # tie-rod force (integrated vehicle); the steering rig passes its shaker
    # amplitude as "parameter".
    amplitude_source: estimator       # modelling choice (see comment)
    force_amplitude: 66.723           # N, 15 lbf: the thesis's check (used with "parameter")
    estimator_time_constant: 0.3      # s, ~4 periods at 14 Hz (modelling choice)
    smoothing_exponent: 8.0           # -, Bouc-Wen n of the sliders (presliding-friction.md)
    # T5.1 C_b2 (K&C): an equivalent viscous damping of the column, friction included.
    # The thesis's element is lossless, so this option keeps the total on the wheel.
    total_column_damping: 0.89        # N m s/rad, T5.1 K&C C_b2 (see comment)
  iwan:
    # The physical pre-sliding element, fitted to eq. 5.6 over 2-20 lbf on the full
    # steering rig (peak SW acceleration) by
    #   nibble-drake steering-identify --json   (= python -m nibble_drake.analysis.identification.identify_steering)
    # DF-fit, checked in the time domain by `nibble-drake backbone --friction iwan`.
    # It sits where the thesis puts f_rp (on the steering wheel, eq. 5.11): only
    # there can an element stiffen the wheel mode to 21 Hz (the rack path reaches
    # the wheel through K_mesh r_p^2 = 2.6 N m/rad). See docs/decisions.md, Steering.
    location: mesh             # modelling choice (see comment)
    form: discrete             # nonparametric slip density (Maxwell-slip core of GMS)
    # Log-spaced slip angles geomspace(1e-4, 4e-3, 6) rad: the grid of the fit.
    element_slip: [0.0001, 0.000209128, 0.000437345, 0.00091461, 0.0019127, 0.004]
    # Fitted (steering-identify, seed 3): N m/rad per element.
    element_stiffness: [463.19, 56.75, 276.26, 143.17, 83.31, 32.14]
    residual_stiffness: 224.61 # N m/rad, fitted (steering-identify): left in gross sliding
    # Magnitudes of the element (both forms): the discrete lists are scaled to them.
    # Fitted values: sum(element_stiffness) and sum(element_stiffness * element_slip).
    stiffness: 1054.82         # N m/rad, K_T (stuck, slipping part), fitted (steering-identify)
    breakaway: 0.59786         # N m, F_S (T5.1 f_sc = 0.452: factor 1.32), fitted
    # Segalman 4-parameter form only (form: segalman), kept for comparison.
    chi: 0.31                  # -, presliding-friction.md SDOF fit
    beta: 0.0                  # -, presliding-friction.md SDOF fit
    n_elements: 12             # -, discretisation of the segalman form
    # Bouc-Wen n of the elements. The fit uses the describing function of this very
    # smoothed element, so n is a model choice: 3 keeps the element law non-stiff.
    smoothing_exponent: 3.0    # -, modelling choice (see comment)
    rack_housing_stiffness: 40671.0   # N/m, K_mesh, T5.1 (stuck in the rig: force << f_r)
    rack_housing_breakaway: 44.48     # N, f_r, T5.1

sensors:                       # Appendix D (Ayglon's instrumentation)
  bandwidth_hz: 50.0           # Hz, App. D "bandwidth of 0 to 50 Hz" (-3 dB; Butterworth assumed)
  accelerometer_filter_order: 2  # App. D "second order low pass"
  gyro_filter_order: 3         # App. D "third order low pass filtering for the rate gyros"
  strain_gauge_filter_order: 2 # assumed like the accelerometers (not stated)
  strain_gauge_gain: 1.0       # -, calibrated (App. D checks it against the shaker load cell)
  sample_rate_hz: 1000.0       # Hz, assumed (MicroAutoBox rate not stated)
  accel_noise_rms: 0.05        # m/s^2, assumed
  gyro_noise_rms: 0.002        # rad/s, assumed
  sw_accel_noise_rms: 0.1      # rad/s^2, assumed
  force_noise_rms: 2.0         # N, assumed

operating:
  speed: 33.528                # m/s, 75 mph: the thesis's critical speed
  condition: road              # road test (App. D)
  left:
    rim_mass: 0.028            # kg, 28 g wheel weight on the left rim (ch. 6-7 tests)
    rim_angle: 0.0
    tread_mass: 0.0
    tread_angle: 0.0
    runout_amplitude: 0.0
    runout_angle: 0.0
    stiffness_variation_1h: 0.0
    stiffness_variation_1h_angle: 0.0
    stiffness_variation_2h: 0.0
    stiffness_variation_2h_angle: 0.0
  right:
    rim_mass: 0.0
    rim_angle: 0.0
    tread_mass: 0.0
    tread_angle: 0.0
    runout_amplitude: 0.0
    runout_angle: 0.0
    stiffness_variation_1h: 0.0
    stiffness_variation_1h_angle: 0.0
    stiffness_variation_2h: 0.0
    stiffness_variation_2h_angle: 0.0
