# The calibration prior of the built-in 2004 F-150 (nibble-priors/1): which parameters a
# calibration may change, how far (plausible range, factors on the published value of
# f150_2004.yaml), their uncertainty class and why the published value is uncertain.
# Readings and ambiguities: ../shared/reference/parameters.md ("?" entries) and
# docs/decisions.md; what drives the critical speed: docs/analysis.md "Why the critical
# speed lies where it does" and "What the crossing window needs". Written for the default
# (iwan) friction; the thesis friction's eq. 5.6 coefficients are facts (the rig facts of
# facts_thesis.yaml), not parameters. Loaded by
# nibble_drake.analysis.calibration.priors.load_priors("f150").
format: nibble-priors/1
vehicle: f150_2004
description: >-
  Calibratable parameters of the built-in F-150 with their plausible ranges, uncertainty
  classes and reasons; docs/calibration.md has the table.
parameters:
  # ------------------------------------------------------------------ steering (T5.1)
  - name: steering.sw_inertia
    scale: [0.8, 1.25]
    class: measured
    source: T5.1 K&C, I_sw = 0.06 kg m^2 (one value, no alternative)
    reason: >-
      A lumped inertia of the wheel and the column (T5.1 "lumped moment of inertia"):
      how much of the column counts is a modelling choice; +-25 % is the thesis's own
      design variation (fig. 7.8), which moves the resonance.
  - name: steering.column_bearing_damping
    scale: [0.25, 2.83]
    class: tuned
    source: fitted residual with the iwan element by steering-identify (0.3143 N m s/rad)
    reason: >-
      T5.1's 0.89 (K&C) / 0.64 (ADAMS) are equivalent viscous values of the column with its
      friction; with the friction explicit only a residual is left, fitted to eq. 5.6
      (docs/decisions.md "Table 5.1 readings"). Up to 0.89 (x2.83) if none of T5.1's value
      is friction. The thesis's missing dissipation at resonance (ch. 7) points up.
  - name: steering.hydraulic_damping
    scale: [0.015, 1.5]
    class: estimated
    source: T5.1 K&C, C_d = 2000 N s/m
    reason: >-
      T5.1 gives 2000 N s/m (K&C) and 30 N s/m (ADAMS) for the rack-housing hydraulic
      damping, a factor 67 apart; the K&C column is kept like the others.
  - name: steering.torsion_bar_stiffness
    scale: [0.8, 3.2]
    class: estimated
    source: T5.1 K&C reading of the scrambled rows, K_tbar = 203.4 N m/rad
    reason: >-
      T5.1's K_mesh2 / K_tbar / B rows are scrambled (parameters.md "?"): 203.4 (K&C) or
      640 (ADAMS) N m/rad; the thesis's checks cannot separate the readings
      (docs/decisions.md), but the vehicle's order-1 level depends on it
      (docs/sensitivity.md).
  - name: steering.assist_rate
    scale: [0.03, 1.2]
    class: estimated
    source: T5.1 K&C reading, B = 108.28 N/rad
    reason: >-
      Scrambled rows (parameters.md "?"): 108.28 (K&C), 71.2 (ADAMS) or 3.67 (other
      sources), printed in N m/rad though B multiplies an angle to give a rack force.
  - name: steering.column_mount_stiffness
    scale: [0.5, 44.2]
    class: estimated
    source: T5.1 ADAMS, K_b2 = 2 N m/rad
    reason: >-
      T5.1 gives 88.42 (K&C) and 2 (ADAMS) N m/rad; 2 was chosen because eq. 5.7 then
      holds (with 88.42 the thesis friction's 15 lbf resonance is 15.4 Hz, not ~13.8) and
      a column-mount bushing holds the wheel's rotation only weakly (docs/decisions.md).
      The rig facts decide between the readings.
  - name: steering.rack_mass
    scale: [0.8, 1.5]
    class: estimated
    source: T5.1 other sources, M_r = 5.38 kg (rack + tie rods)
    reason: >-
      T5.1 lists 60 kg "with axle" (K&C, a rig's moving mass) and 5.38 kg (other sources,
      parameters.md "?"); how much of the tie rods and of the pinion's reflected inertia
      moves with the rack is not stated.
  - name: steering.column_damping
    scale: [0.5, 2.0]
    class: estimated
    source: T5.1 other sources, C_sc = 0.2 N m s/rad
    reason: >-
      A literature ("other sources") structural damping of the column, not measured on
      this truck; lumped with C_tbar across the torsion bar (docs/decisions.md).
  # ---------------------------------------------------- steering friction (iwan element)
  - name: friction.iwan.stiffness_scale
    scale: [0.7, 1.4]
    class: tuned
    source: iwan element fitted to eq. 5.6 on the isolated steering rig (steering-identify)
    reason: >-
      The element is this project's fit of eq. 5.6 (the thesis's variable k_mesh2 has no
      physical value, ch. 5 "lacking in physical basis"); which modal test eq. 5.6
      describes (isolated steering or the far knuckle on its tie rod) is a reading
      (docs/decisions.md). The thesis's "compliant frictional stiffness" (fig. 7.9) is
      varied +-20 %; the rig facts bound it.
  - name: friction.iwan.breakaway
    scale: [0.38, 1.51]
    class: tuned
    source: fitted (steering-identify), 0.598 N m = 1.32 x T5.1's f_sc
    reason: >-
      The fit keeps the slip torque within a factor 2 of T5.1's static rack-pinion
      friction f_sc = 0.452 N m (0.226-0.904 N m, these factors); the amplitude at which the
      element slips sets how far the SW mode softens at 28 g.
  - name: friction.iwan.residual_stiffness
    scale: [0.5, 2.0]
    class: tuned
    source: fitted (steering-identify), 224.61 N m/rad
    reason: >-
      The stiffness left in gross sliding, fitted to eq. 5.6's high-force end (20 lbf);
      eq. 5.6 beyond 20 lbf is an extrapolation.
  # ------------------------------------------------------------- suspension (T4.2)
  - name: suspension.tie_rod_stiffness
    scale: [0.8, 2.0]
    class: estimated
    source: T4.2, K_tr = 650 kN/m
    reason: >-
      T4.2 650 kN/m, ~700 kN/m in other literature (parameters.md); an effective value
      (joints, rack mounts) far below a steel rod's own axial stiffness. The thesis says a
      stiffer tie rod reduced its tie-rod force gap (ch. 7) and it places the toe mode with
      I_t (docs/analysis.md "What the crossing window needs").
  - name: suspension.kingpin_inertia
    scale: [0.8, 2.0]
    class: estimated
    source: T4.2, I_t = 1.2 kg m^2
    reason: >-
      The wheel and tire about the kingpin axis: a 52 kg assembly of 0.38 m radius has a
      diametral inertia of 1.5-2 kg m^2 before its offset from the axis, so 1.2 is low
      (docs/analysis.md); with K_tr it places the toe mode, which veers with the SW mode.
  - name: suspension.tie_rod_damping
    scale: [0.25, 4.0]
    class: estimated
    source: assumed, 100 N s/m (zeta ~1 % of the toe mode)
    reason: >-
      Not tabulated (T4.2): a light structural damping assumed by this project; it damps
      the toe mode the SW mode veers with.
  - name: suspension.lca_bushing_axial_stiffness
    scale: [0.7, 1.4]
    class: measured
    source: T4.2, K_lca = 497500 (printed N/mm, read N/m)
    reason: >-
      Printed "N/mm" (parameters.md "?"); N/m is the consistent reading (with K_uca and the
      ~30x radial ratio). The fore-aft bushing compliance shapes the T1H load path (ch. 8).
  - name: suspension.uca_bushing_axial_stiffness
    scale: [0.7, 1.4]
    class: measured
    source: T4.2, K_uca = 303000 N/m
    reason: >-
      A table value (Cherian's ADAMS set); the fore-aft compliance shapes the T1H load path
      and the hub's fore-aft mode (ch. 8).
  - name: suspension.bushing_radial_to_axial_ratio
    scale: [0.5, 2.0]
    class: estimated
    source: ch. 4, "about 30 times stiffer radially"
    reason: >-
      A rule of thumb in the text, not a measurement; the radial compliance is this
      project's addition (issue 5), the thesis modelled the axial slide only.
  # ----------------------------------------------------------------- tire (T3.2 and not)
  - name: tire.cornering_stiffness
    scale: [0.5, 1.5]
    class: estimated
    source: public-figure estimate, 68755 N/rad (~0.17 /deg at the corner load)
    reason: >-
      Not tabulated for the P275/65R18 (T3.1's k_s = 15000 N/rad is a passenger-tire
      literature value); the thesis names the idealised lateral tire force among the causes
      of its tie-rod force gap (ch. 7), and C_alpha x trail is ~20 % of the toe stiffness.
  - name: tire.aligning_stiffness
    absolute: [0.0, 2750.0]
    class: estimated
    source: not modelled by the thesis (steady F_y = C_alpha psi only), 0 N m/rad
    reason: >-
      A real tire has a self-aligning moment (2750 N m/rad = a 40 mm pneumatic trail at
      C_alpha); it raises the toe mode (docs/analysis.md "What the crossing window needs").
      With a relaxation length it makes the axle's toe mode unstable (docs/decisions.md).
  - name: tire.relaxation_length
    absolute: [0.0, 0.45]
    class: estimated
    source: not modelled by the thesis (steady F_y), 0 m
    reason: >-
      A real tire's lateral force lags the slip by a relaxation length of the order of the
      contact length to a tire radius (0.3-0.45 m tried in docs/analysis.md); it lowers the
      toe mode and moves the iwan axle's critical speed from 84 to 79-80 mph.
  - name: tire.rolling_radius
    scale: [0.99, 1.02]
    class: measured
    source: T3.2, R = 0.38195 m
    reason: >-
      The thesis maps 75 mph to 13.8 Hz, which needs R = 0.3867 m (x1.012), T3.2 gives
      0.38195 m; every critical speed moves with R (docs/analysis.md).
  - name: tire.tangential.k
    scale: [0.8, 1.25]
    class: measured
    source: T3.2, k_x = 264964 N/m (Dillinger's GA-identified set)
    reason: >-
      Identified on a drum for this tire size, not on the test truck's tires; the
      tangential sidewall carries the T1H that drives the tie rod (ch. 6, fig. 6.11).
  - name: tire.hub_inertia
    scale: [0.8, 1.25]
    class: estimated
    source: derived m_H R_H^2 = 0.474 kg m^2 (not tabulated for Model 5)
    reason: >-
      Not in T3.2; taken with T3.1's ratio I_H = m_H R_H^2 (vehicle file comment).
  - name: sensors.strain_gauge_gain
    scale: [0.5, 2.0]
    class: estimated
    source: App. D calibration against the shaker's load cell, 1.0
    reason: >-
      The thesis names the tie-rod gauges' calibration among the causes of its factor-2
      tie-rod force gap ("the gain values for converting voltage to force were very large",
      ch. 7). It acts only on facts read by the gauge (gauge: true).
