# The built-in calibrated F-150 (`--vehicle f150-calibrated`, issue 26): a second vehicle
# beside the published one, never a change to it. Made by
#   nibble-drake calibrate --facts thesis --time-domain-rig --out DIR   (DIR/vehicle_overlay.yaml)
# on the published F-150 with the prior nibble_drake/vehicles/priors_f150.yaml (screen, then
# the 6 best parameters fitted on the fast paths, then the rig facts corrected to the
# time domain and refitted with the friction element's shape); checked in the time domain. Each change
# is justified in docs/calibration.md ("The calibrated vehicle"); the slow test
# test_calibrate_command_reproduces_the_builtin_vehicle checks that the command still
# writes these values.
# Vehicle overlay written by `nibble-drake calibrate` (issue 26): merged over the built-in
# 2004 F-150 by --vehicle PATH. Only the changed parameters; SI values.
# Facts: thesis (--facts thesis).
name: "2004 Ford F-150 4x4 SuperCrew (calibrated)"
tire:
  # tire.relaxation_length: published 0; 90 % interval 0.044803-0.45; plausible 0-0.45 (SI),
  # estimated; identifiability 0.13. Why uncertain: A real tire's lateral force lags the slip
  # by a relaxation length of the order of the contact length to a tire radius (0.3-0.45 m
  # tried in docs/analysis.md); it lowers the toe mode and moves the iwan axle's critical
  # speed from 84 to 79-80 mph.
  relaxation_length: 0.3282109016390617
steering:
  # steering.torsion_bar_stiffness: x0.8057 of the published 203.4; 90 % interval
  # 162.72-181.754; plausible x0.8-3.2, estimated; identifiability 0.97. Why uncertain: T5.1's
  # K_mesh2 / K_tbar / B rows are scrambled (parameters.md "?"): 203.4 (K&C) or 640 (ADAMS) N
  # m/rad; the thesis's checks cannot separate the readings (docs/decisions.md), but the
  # vehicle's order-1 level depends on it (docs/sensitivity.md).
  torsion_bar_stiffness: 163.8701944479406
  # steering.sw_inertia: x1.038 of the published 0.06; 90 % interval 0.0535878-0.0723835;
  # plausible x0.8-1.25, measured; identifiability 0.29. Why uncertain: A lumped inertia of
  # the wheel and the column (T5.1 "lumped moment of inertia"): how much of the column counts
  # is a modelling choice; +-25 % is the thesis's own design variation (fig. 7.8), which moves
  # the resonance.
  sw_inertia: 0.06228056945660257
friction:
  iwan:
    # friction.iwan.stiffness_scale: x1.019 of the published 1; 90 % interval 0.878973-1.18114;
    # plausible x0.7-1.4, tuned; identifiability 0.72. Why uncertain: The element is this
    # project's fit of eq. 5.6 (the thesis's variable k_mesh2 has no physical value, ch. 5
    # "lacking in physical basis"); which modal test eq. 5.6 describes (isolated steering or the
    # far knuckle on its tie rod) is a reading (docs/decisions.md). The thesis's "compliant
    # frictional stiffness" (fig. 7.9) is varied +-20 %; the rig facts bound it.
    stiffness: 1074.7710793420556
    # friction.iwan.residual_stiffness: x1.095 of the published 224.61; 90 % interval
    # 216.23-279.695; plausible x0.5-2, tuned; identifiability 1.00. Why uncertain: The
    # stiffness left in gross sliding, fitted to eq. 5.6's high-force end (20 lbf); eq. 5.6
    # beyond 20 lbf is an extrapolation.
    residual_stiffness: 250.57515052582883
    # friction.iwan.breakaway: x0.9682 of the published 0.59786; 90 % interval
    # 0.539227-0.621418; plausible x0.38-1.51, tuned; identifiability 0.99. Why uncertain: The
    # fit keeps the slip torque within a factor 2 of T5.1's static rack-pinion friction f_sc =
    # 0.452 N m (0.226-0.904 N m, these factors); the amplitude at which the element slips sets
    # how far the SW mode softens at 28 g.
    breakaway: 0.5788659060699167
suspension:
  # suspension.tie_rod_stiffness: x0.9459 of the published 650000; 90 % interval
  # 554389-681861; plausible x0.8-2, estimated; identifiability 0.90. Why uncertain: T4.2 650
  # kN/m, ~700 kN/m in other literature (parameters.md); an effective value (joints, rack
  # mounts) far below a steel rod's own axial stiffness. The thesis says a stiffer tie rod
  # reduced its tie-rod force gap (ch. 7) and it places the toe mode with I_t
  # (docs/analysis.md "What the crossing window needs").
  tie_rod_stiffness: 614830.2858038372
