"""Assemble a corner Diagram by hand from the nibble_drake systems, swap the
friction model, simulate, and read the Appendix D outputs.

This is what :func:`nibble_drake.diagrams.corner.build_corner` does for you;
written out so that a user can replace any subsystem (a different tire, a
measured force-variation source, another friction law) while keeping the
named ports.

Run:  python examples/corner_by_hand.py [--friction iwan|thesis|linear] [--duration-s 1.0]
"""

import argparse
import dataclasses as dc
import sys

import numpy as np
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import Adder, ConstantVectorSource, LogVectorOutput

from nibble_drake import units
from nibble_drake.analysis.signals import order_amplitudes
from nibble_drake.diagrams.corner import far_side_equivalent
from nibble_drake.simulation import advance, make_simulator, simulator_config
from nibble_drake.systems.friction import add_steering_friction
from nibble_drake.systems.steering import Steering
from nibble_drake.systems.suspension import add_suspension, default_static_wheel_load
from nibble_drake.systems.tire import NonuniformTire, set_periodic_initial_state
from nibble_drake.vehicle import load_vehicle


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--friction", default="linear", choices=["iwan", "thesis", "linear"])
    parser.add_argument("--duration-s", type=float, default=1.0)
    parser.add_argument("--speed-mph", type=float, default=75.0)
    parser.add_argument("--imbalance-g", type=float, default=28.0)
    args = parser.parse_args(argv)

    truck = load_vehicle()  # the built-in F-150
    # The rack's far end: the mirrored corner's static rack stiffness and its
    # static tie-rod load (which balances ours at curb).
    k_far, far_preload = far_side_equivalent(truck)
    truck = dc.replace(truck, steering=dc.replace(truck.steering, other_side_stiffness=k_far))
    speed = units.mph_to_mps(args.speed_mph)
    wheel = dc.replace(truck.operating.left, rim_mass=units.g_to_kg(args.imbalance_g))

    builder = DiagramBuilder()
    # 1. Suspension plant (named "plant") and its loads system; the tire carries
    #    the static load and its tread ring, so the knuckle does not.
    hub_load = default_static_wheel_load(truck, include_tread_ring_mass=False)
    susp = add_suspension(builder, truck, sides=("left",), include_tread_ring_mass=False,
                          static_wheel_load=0.0)
    # 2. The nonuniform tire, closed around the hub.
    tire = builder.AddNamedSystem("tire_left", NonuniformTire(
        tire=truck.tire, nonuniformity=wheel, speed=speed, condition="road",
        static_load=hub_load))
    builder.Connect(susp.loads.GetOutputPort("left_hub_state"), tire.GetInputPort("hub_state"))
    builder.Connect(tire.GetOutputPort("hub_force"), susp.loads.GetInputPort("left_hub_force"))
    # 3. The steering on the tie rod, and the friction model of our choice.
    steering = builder.AddNamedSystem("steering", Steering(params=truck.steering))
    far = builder.AddSystem(ConstantVectorSource([far_preload]))
    rack_in = builder.AddSystem(Adder(2, 1))
    builder.Connect(susp.loads.GetOutputPort("rack_force"), rack_in.get_input_port(0))
    builder.Connect(far.get_output_port(), rack_in.get_input_port(1))
    builder.Connect(rack_in.get_output_port(), steering.GetInputPort("tie_rod_force"))
    builder.Connect(steering.GetOutputPort("rack_state"), susp.loads.GetInputPort("rack_state"))
    add_steering_friction(builder, steering, truck, model=args.friction,
                          tie_rod_force_port=susp.loads.GetOutputPort("rack_force"))
    # 4. Log two Appendix D channels at the DAQ rate.
    sw_log = LogVectorOutput(steering.GetOutputPort("sw_angular_acceleration"), builder, 1e-3)
    tr_log = LogVectorOutput(susp.loads.GetOutputPort("left_tie_rod_force"), builder, 1e-3)
    diagram = builder.Build()

    sim = make_simulator(diagram, config=simulator_config(accuracy=1e-5, max_step_size=1e-3))
    ctx = sim.get_mutable_context()
    susp.set_curb_state(susp.plant.GetMyMutableContextFromRoot(ctx))  # consistent start
    set_periodic_initial_state(tire, ctx)
    advance(sim, args.duration_s, label="hand-built corner")

    wheel_hz = units.wheel_frequency_hz(speed, truck.tire.rolling_radius)
    t = sw_log.FindLog(ctx).sample_times()
    sw = sw_log.FindLog(ctx).data()[0]
    tr = tr_log.FindLog(ctx).data()[0]
    settle = 0.5 * args.duration_s
    sw1 = order_amplitudes(t, sw, wheel_hz=wheel_hz, settle_s=settle)[1].amplitude
    tr1 = order_amplitudes(t, tr, wheel_hz=wheel_hz, settle_s=settle)[1].amplitude
    print(f"{args.friction} friction, {args.speed_mph:g} mph, {args.imbalance_g:g} g: "
          f"order-1 SW acceleration {units.rad_to_deg(sw1):.1f} deg/s^2, "
          f"tie-rod force {tr1:.1f} N")
    return {"sw_accel_order1_dps2": float(units.rad_to_deg(sw1)),
            "tie_rod_force_order1_N": float(tr1), "samples": int(np.size(t))}


if __name__ == "__main__":
    main()
    sys.exit(0)
