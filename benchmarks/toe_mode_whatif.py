"""What-if, not a correction: where the knuckle's toe mode puts the order-1 crossing.

Run from the repository root (about 3-6 min on 2 cores; harmonic balance, no time domain):

    python benchmarks/toe_mode_whatif.py [--speeds-mph 55:95:1] [--imbalance-g 28]
        [--frictions iwan,thesis]

The thesis says (ch. 4) that the stiff tie rod keeps the kingpin (toe) mode "much higher
than the range of consideration"; with its own Table 4.2 values (I_t = 1.2 kg m^2, K_tr =
650 kN/m) this model puts that mode at 16.2 Hz on the suspension rig (inner tie rod
fixed), and on the front axle the steering-wheel mode veers with the in-phase knuckle
steer (docs/analysis.md). This script raises the toe mode the two ways the rig's
sensitivities name (a smaller kingpin inertia, a stiffer tie rod), and changes it by the
two tire effects the thesis's steady F_y = -C_alpha psi leaves out (the self-aligning
moment, the relaxation length), and reports, on the
front axle with the 28 g left-rim weight:

* the rig's toe-mode frequency (inner tie rod fixed, the thesis's stand-alone check);
* the order-1 crossings with the friction at each speed's own amplitude (the numbers of
  ``nibble-drake campbell --model axle --friction-state operating``);
* the harmonic-balance critical speed and the response at 75 mph (``nibble-drake sweep
  --model axle --method periodic``).

Every variant is a what-if: none of them is applied to the vehicle file (the thesis's
values stand). Prints one JSON object; docs/analysis.md "What the crossing window needs".
"""

import dataclasses as dc
import json
import sys

from nibble_drake.diagrams.suspension_rig import rig_modes

sys.path.insert(0, __file__.rsplit("/", 1)[0])
from critical_speed_by_friction import measure, study_arguments  # noqa: E402  (sibling)

VARIANTS = {
    "thesis values (I_t 1.2 kg m^2, K_tr 650 kN/m)": {},
    "I_t 0.8 kg m^2": {"suspension": {"kingpin_inertia": 0.8}},
    "I_t 0.6 kg m^2": {"suspension": {"kingpin_inertia": 0.6}},
    "K_tr 1300 kN/m": {"suspension": {"tie_rod_stiffness": 1.3e6}},
    # the tire's self-aligning moment, which the thesis's F_y-only tire leaves out:
    # pneumatic trail 40 mm times C_alpha (quasi-static, no relaxation)
    "aligning moment 2750 N m/rad": {"tire": {"aligning_stiffness": 2750.0}},
    # the lateral force's first-order lag (absent from the thesis's steady F_y)
    "lateral relaxation 0.3 m": {"tire": {"relaxation_length": 0.3}},
    "lateral relaxation 0.45 m": {"tire": {"relaxation_length": 0.45}},
}


def rig_toe_hz(vehicle):
    """Toe mode of the suspension rig (inner tie rod fixed, toe free), Hz."""
    toe = [m["frequency_hz"] for m in rig_modes(vehicle)
           if m["label"] == "toe about kingpin" and not m["overdamped"]]
    return min(toe) if toe else None


def main(argv=None):
    args, base, speeds, frictions = study_arguments(
        argv, description=__doc__.split("\n\n")[0], frictions="iwan,thesis",
        speeds_mph="55:95:1")
    out = {}
    for name, change in VARIANTS.items():
        vehicle = dc.replace(base, **{part: dc.replace(getattr(base, part), **values)
                                      for part, values in change.items()})
        sys.stderr.write(f"variant: {name}\n")
        res = measure(vehicle, "axle", frictions, speeds)
        out[name] = {
            "changes": change, "rig_toe_mode_hz": rig_toe_hz(vehicle),
            "by_friction": {fm: {
                "critical_speed_mph": r["critical_speed_mph"], "peak_dps2": r["peak_dps2"],
                "at_75_mph_dps2": (r["at_75_mph"] or {}).get("sw_accel_order1_dps2"),
                "crossings": r["crossings"]} for fm, r in res.items()}}
    print(json.dumps({"imbalance_g": args.imbalance_g, "speeds_mph": speeds, "model": "axle",
                      "variants": out}, default=float))


if __name__ == "__main__":
    main()
