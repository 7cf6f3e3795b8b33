# The built-in calibrated F-150 (`--vehicle f150-calibrated`, issue 26): a second vehicle
# beside the published one, never a change to it. Made by
#   nibble-drake calibrate --facts thesis --out DIR      (DIR/vehicle_overlay.yaml)
# on the published F-150 with the prior nibble_drake/vehicles/priors_f150.yaml (screen, then
# the 6 best parameters fitted on the fast paths); checked in the time domain. Each change
# is justified in docs/calibration.md ("The calibrated vehicle"); the slow test
# test_calibrate_command_reproduces_the_builtin_vehicle checks that the command still
# writes these values.
# Vehicle overlay written by `nibble-drake calibrate` (issue 26): merged over the built-in
# 2004 F-150 by --vehicle PATH. Only the changed parameters; SI values.
# Facts: thesis (--facts thesis).
name: "2004 Ford F-150 4x4 SuperCrew (calibrated)"
tire:
  # tire.relaxation_length: published 0; 90 % interval 0.108593-0.45; plausible 0-0.45 (SI),
  # estimated; identifiability 0.75. Why uncertain: A real tire's lateral force lags the slip
  # by a relaxation length of the order of the contact length to a tire radius (0.3-0.45 m
  # tried in docs/analysis.md); it lowers the toe mode and moves the iwan axle's critical
  # speed from 84 to 79-80 mph.
  relaxation_length: 0.3381718730743234
  # tire.rolling_radius: x1.006 of the published 0.38195; 90 % interval 0.379471-0.3893;
  # plausible x0.99-1.02, measured; identifiability 0.30. Why uncertain: The thesis maps 75
  # mph to 13.8 Hz, which needs R = 0.3867 m (x1.012), T3.2 gives 0.38195 m; every critical
  # speed moves with R (docs/analysis.md).
  rolling_radius: 0.3843541147119292
steering:
  # steering.torsion_bar_stiffness: x0.8374 of the published 203.4; 90 % interval
  # 169.548-171.094; plausible x0.8-3.2, estimated; identifiability 1.00. Why uncertain:
  # T5.1's K_mesh2 / K_tbar / B rows are scrambled (parameters.md "?"): 203.4 (K&C) or 640
  # (ADAMS) N m/rad; the thesis's checks cannot separate the readings (docs/decisions.md), but
  # the vehicle's order-1 level depends on it (docs/sensitivity.md).
  torsion_bar_stiffness: 170.31947844494405
suspension:
  # suspension.tie_rod_stiffness: x0.9293 of the published 650000; 90 % interval
  # 542680-672380; plausible x0.8-2, estimated; identifiability 0.93. Why uncertain: T4.2 650
  # kN/m, ~700 kN/m in other literature (parameters.md); an effective value (joints, rack
  # mounts) far below a steel rod's own axial stiffness. The thesis says a stiffer tie rod
  # reduced its tie-rod force gap (ch. 7) and it places the toe mode with I_t
  # (docs/analysis.md "What the crossing window needs").
  tie_rod_stiffness: 604058.7015044678
  # suspension.uca_bushing_axial_stiffness: x0.9888 of the published 303000; 90 % interval
  # 223907-400873; plausible x0.7-1.4, measured; identifiability 0.01. Why uncertain: A table
  # value (Cherian's ADAMS set); the fore-aft compliance shapes the T1H load path and the
  # hub's fore-aft mode (ch. 8).
  uca_bushing_axial_stiffness: 299596.49478688935
friction:
  iwan:
    # friction.iwan.residual_stiffness: x1.016 of the published 224.61; 90 % interval
    # 217.288-239.474; plausible x0.5-2, tuned; identifiability 1.00. Why uncertain: The
    # stiffness left in gross sliding, fitted to eq. 5.6's high-force end (20 lbf); eq. 5.6
    # beyond 20 lbf is an extrapolation.
    residual_stiffness: 228.1114644924643
