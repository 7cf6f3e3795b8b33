# The thesis's facts about the 2004 Ford F-150 SuperCrew's front end (nibble-facts/1).
#
# Only what the thesis text states (../shared/reference/thesis.txt; "l. N" = its line).
# Its measured curves (Figs. 5.4, 7.1-7.6, 8.1) are not in the text, so no measured
# steering-wheel acceleration level and no measured tie-rod force amplitude is given here:
#   - SW level at the critical speed: the thesis says only that ~400 deg/s^2 ("barely
#     acceptable") is reached "even with modest tire nonuniformity" near 75 mph
#     (abstract l. 42-45, ch. 8 l. 4703-4707) and that its model was "significantly
#     greater than what is measured" near resonance (ch. 7 l. 4480-4483): no number.
#   - tie-rod force: "the simulated force variation was about one-half of what was
#     measured" (ch. 7 l. 4503-4505), neither figure given. The force eq. 5.6 needs at
#     13.8 Hz is given below as a DERIVED fact.
# Loaded by nibble_drake.analysis.calibration.facts.load_facts("thesis"); the format is
# documented there and in docs/calibration.md. Conditions in mph / g / lbf (edge units).
format: nibble-facts/1
name: thesis
description: >-
  Facts the thesis (the 2004 F-150 steering-nibble model; experiments by Ayglon [6],
  App. D) states about the truck: the critical speed and its frequency with 28 g on the rim, the
  steering modal test's softening law (eq. 5.6), the tie-rod force that law needs at the
  critical frequency (derived), and the four parameter variations of ch. 7 (the thesis
  model's simulations, qualitative; held out).
facts:
  # ---------------------------------------------------------------- road: critical speed
  - name: critical_speed_28g
    kind: critical_speed
    quantity: speed
    conditions: {imbalance_g: 28, speed_range_mph: [60, 90]}
    value: 75.0
    uncertainty: 1.44
    unit: mph
    source: >-
      Abstract (l. 33-45: "at 13.8 Hz, a frequency corresponding to the tire/wheel rotational
      rate at a vehicle speed of 75 mph"; "the critical speed of 75 mph"); ch. 7 Model
      Validation (l. 4466-4480: 28 g imbalance at 65, 70, 75, 80 mph, Fig. 7.1 measured,
      "the response increasing toward the critical speed which corresponds to the resonant
      frequency of 13.8 Hz"); ch. 8 Conclusions (l. 4664-4686).
    status: measured
    note: >-
      Road tests at 65-80 mph in 5 mph steps only (App. D l. 6985-6990; l. 7027-7029 "only
      conducted at 5 mph increments in the range of the critical speed"): the peak is known
      to the grid, a uniform +-2.5 mph, whose 1-sigma is 5/sqrt(12) = 1.44 mph. The thesis
      says the critical speed holds "for a range of tire nonuniformities"; 28 g is the
      imbalance of its validation runs (ch. 7).
  - name: critical_frequency_28g
    kind: critical_speed
    quantity: frequency
    conditions: {imbalance_g: 28, speed_range_mph: [60, 90]}
    value: 13.8
    uncertainty: 0.3
    unit: Hz
    source: >-
      Abstract (l. 35-37); ch. 7 (l. 4478-4479 "the resonant frequency of 13.8 Hz"); ch. 8
      (l. 4681-4682 "At the critical speed of 75 mph, the first harmonic corresponds to an
      excitation frequency of roughly 13.8 Hz").
    status: measured
    note: >-
      The first wheel order at the critical speed, so not independent of
      critical_speed_28g: 75 mph and 13.8 Hz imply a rolling radius of 0.3867 m, the
      vehicle file's T3.2 radius 0.38195 m puts 13.8 Hz at 74.1 mph (docs/analysis.md).
      1-sigma: the speed's 1.44 mph is 0.27 Hz; "roughly" rounded up to 0.3 Hz.

  # ------------------------------------------------- steering modal test: eq. 5.6 backbone
  # f_n = 21.286 exp(-0.0281 F_TR), F_TR the tie-rod (shaker) force amplitude in lbf, fitted
  # to the measured resonances of Fig. 5.4 (Ayglon [6]); measured over about 2-20 lbf
  # (docs/validation.md rows 2-3). Values: eq. 5.6 evaluated (tests check them against
  # nibble_drake.systems.friction.empirical_resonance_hz).
  - name: rig_resonance_2lbf
    kind: rig_resonance
    conditions: {force_lbf: 2, rig: steering}
    value: 20.123
    uncertainty: 0.15
    unit: Hz
    source: &eq56 >-
      Ch. 5 Steering Model Refinement (l. 3566-3583): Fig. 5.4 "Nonlinear Resonance
      Phenomenon [6]" and eq. 5.6, the empirical law of the steering wheel's resonance
      against the tie-rod force amplitude; App. D Modal Testing (shaker on the outer tie-rod
      end, l. 7033-7052).
    status: measured
    note: &eq56note >-
      A point of the fitted law, inside its measured force range. The thesis gives no
      scatter of Fig. 5.4: the 1-sigma 0.15 Hz is this project's choice (half the 0.3 Hz
      within which issue 26 asks the rig to follow eq. 5.6). Peak SW acceleration on the
      isolated steering (docs/decisions.md "Which modal test eq. 5.6 describes").
  - name: rig_resonance_5lbf
    kind: rig_resonance
    conditions: {force_lbf: 5, rig: steering}
    value: 18.496
    uncertainty: 0.15
    unit: Hz
    source: *eq56
    status: measured
    note: *eq56note
  - name: rig_resonance_10lbf
    kind: rig_resonance
    conditions: {force_lbf: 10, rig: steering}
    value: 16.072
    uncertainty: 0.15
    unit: Hz
    source: *eq56
    status: measured
    note: *eq56note
  - name: rig_resonance_15lbf
    kind: rig_resonance
    conditions: {force_lbf: 15, rig: steering}
    value: 13.965
    uncertainty: 0.15
    unit: Hz
    source: *eq56
    status: measured
    note: *eq56note
  - name: rig_resonance_20lbf
    kind: rig_resonance
    conditions: {force_lbf: 20, rig: steering}
    value: 12.134
    uncertainty: 0.15
    unit: Hz
    source: *eq56
    status: measured
    note: *eq56note

  # ------------------------------------------------------- tie-rod force (derived)
  - name: tie_rod_force_75mph_28g
    kind: tie_rod_force
    channel: tie_rod_force
    conditions: {speed_mph: 75, imbalance_g: 28}
    value: 68.6
    uncertainty: 7.0
    unit: N
    source: >-
      Abstract (l. 35-38) and ch. 8 (l. 4664-4669): "at 13.8 Hz ... the tie rod forces
      generated for a range of tire nonuniformities serve to excite an equivalent resonant
      mode of the steering system at approximately the same frequency"; eq. 5.6 (l. 3579).
    status: derived
    note: >-
      Not a measurement in the text: the tie-rod force amplitude at which eq. 5.6 puts the
      steering resonance at 13.8 Hz, F = ln(21.286 / 13.8) / 0.0281 = 15.42 lbf = 68.6 N,
      which is what the thesis's argument says the truck's tie rod carries at 75 mph
      (docs/analysis.md "Why the critical speed lies where it does"). Channel: the loaded
      (left) tie rod, the thesis's quarter-car model having one tie rod on the rack; a
      physical force (gauge: false), as the modal test's load cell measured eq. 5.6's F.
      1-sigma: 13.8 +- 0.3 Hz maps to +-3.4 N; doubled for "approximately the same
      frequency" and for the imbalance, which the statement leaves open.

  # ---------------------------------- ch. 7 parameter variations (held out, qualitative)
  # Figs. 7.7-7.10 [5] are simulations of the thesis's own tuned model, not measurements,
  # and the text states their result in words only; the imbalance is not stated (28 g, the
  # validation case, is used). Parameter names and percentages as in
  # nibble_drake.analysis.studies.vehicle_sensitivity.THESIS_VARIATIONS. The thresholds are
  # this project's reading of the words, stated in each note.
  - name: variation_column_damping
    kind: order1_amplitude
    channel: sw_accel
    conditions: {speed_mph: 75, imbalance_g: 28}
    variation: {parameter: steering.column_bearing_damping, scale: 1.5}
    change: relative
    expect: decrease
    unit: "-"
    source: >-
      Ch. 7 Parameter Variation, Fig. 7.7 "Steering Column Damping Variation [5]" (l.
      4550-4559): "modified by +-50% ... did not significantly affect the response of the
      steering except for the critical speed of 75 mph ... At 75 mph, the increased damping
      limits the resonant response."
    status: derived
    note: >-
      The thesis model's simulation, qualitative: +50 % column damping lowers the order-1
      SW acceleration at 75 mph. The chapter's list names "the hydraulic damping (viscous
      damping between the rack and rack housing)" (l. 4543-4546) but the figure and its
      text vary the column bushing damping; the latter (C_b2) is used.
    holdout: true
  - name: variation_sw_inertia
    kind: critical_speed
    quantity: speed
    conditions: {imbalance_g: 28, speed_range_mph: [60, 90]}
    variation: {parameter: steering.sw_inertia, scale: 1.25}
    change: difference
    expect: large
    threshold: 1.44
    unit: mph
    source: >-
      Ch. 7 Parameter Variation, Fig. 7.8 "Steering Wheel Inertia Variation [5]" (l.
      4561-4568): "modified by +-25%. This change has a noticeable effect ... effectively
      shifts the location of the resonant frequency."
    status: derived
    note: >-
      The thesis model's simulation, qualitative: +25 % SW inertia moves the critical
      speed. Read as a shift of at least the critical speed's own 1-sigma (1.44 mph); the
      direction is not stated.
    holdout: true
  - name: variation_friction_stiffness
    kind: critical_speed
    quantity: speed
    conditions: {imbalance_g: 28, speed_range_mph: [60, 90]}
    variation: {parameter: friction.iwan.stiffness_scale, scale: 0.8}
    change: difference
    expect: large
    threshold: 1.44
    unit: mph
    source: >-
      Ch. 7 Parameter Variation, Fig. 7.9 "Compliant Frictional Stiffness Variation [5]" (l.
      4571-4577): "changed by +-20% ... friction had a significant effect on the system
      response ... effectively modifies the resonant frequency by affecting how much
      sticking is involved."
    status: derived
    note: >-
      The thesis model's simulation, qualitative: -20 % compliant friction stiffness (all
      stiffnesses of the steering-wheel friction element, friction.iwan.stiffness_scale)
      moves the critical speed by at least its 1-sigma (1.44 mph); direction not stated.
    holdout: true
  - name: variation_torsion_bar
    kind: critical_speed
    quantity: level
    conditions: {imbalance_g: 28, speed_range_mph: [60, 90]}
    variation: {parameter: steering.torsion_bar_stiffness, scale: 1.2}
    change: relative
    expect: small
    threshold: 0.1
    unit: "-"
    source: >-
      Ch. 7 Parameter Variation, Fig. 7.10 "Torsion Bar Stiffness Variation [5]" (l.
      4580-4584): "by +-20%. The effects ... were relatively small despite the large
      changes ... not found to be a key parameter."
    status: derived
    note: >-
      The thesis model's simulation, qualitative: +20 % torsion bar changes the peak
      order-1 SW acceleration little. "Small" read as under half the parameter's relative
      change (|change| <= 10 % for 20 %).
    holdout: true
