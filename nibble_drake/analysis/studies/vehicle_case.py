"""The vehicle's speed case: one speed and one set of wheel weights -> order-1 responses.

The case function of the ``sweep`` and ``population`` studies
(:mod:`nibble_drake.analysis.studies.study_models`). Pure function of its keyword
arguments (the vehicle travels as YAML text), so process pools and Dask
workers can run it and a resumed study gives identical results.

Methods:
    ``time``: the integrated Diagram in the time domain
        (:func:`nibble_drake.analysis.time_domain.vehicle_run.simulate_vehicle`), the reference.
    ``linear`` / ``periodic``: the linearised model / the periodic steady state with
        describing functions for the friction (the response of
        :func:`nibble_drake.analysis.linear.vehicle.order1_response`, evaluated through
        :mod:`nibble_drake.analysis.linear.vehicle.response`).

The linear model of each (vehicle, model, speed, condition, friction) is built once per
process and reused (:func:`linear_model`, an LRU cache): a population of N tires over K
speeds costs K linearisations per worker, not N K. A case is then a phasor sum
(``linear``) or one harmonic-balance solve (``periodic``). A wheel weight enters as its
exact blocked force ``m R_H Omega^2 e^{ja} [j, -1]``; any other nonuniformity (run-out)
through ``linear.vehicle.blocked_hub_force`` on the tire of that speed's model.
"""

import functools
import importlib.util
import math
import time

from nibble_drake import units
from nibble_drake.errors import InputError
from nibble_drake.params import Nonuniformity

METHODS = ("time", "periodic", "linear")


@functools.lru_cache(maxsize=8)
def _vehicle(vehicle_yaml):
    from nibble_drake.vehicle import load_vehicle

    return load_vehicle(data=vehicle_yaml)


@functools.lru_cache(maxsize=256)
def linear_model(vehicle_yaml, model, speed_mph, condition, friction):
    """The vehicle's linear model at ``speed_mph`` (cached per process; see module doc)."""
    from nibble_drake.analysis.linear.vehicle import linearize_vehicle

    return linearize_vehicle(_vehicle(vehicle_yaml), model=model,
                             speed=units.mph_to_mps(speed_mph), condition=condition,
                             friction_model=friction)


def _order1(vehicle_yaml, *, model, speed_mph, condition, friction, method, nonuniformity):
    """Order-1 responses on the cached linear model (the keys of ``order1_response``)."""
    from nibble_drake.analysis.linear import vehicle as vl
    from nibble_drake.analysis.linear.vehicle import response as vr
    from nibble_drake.systems.tire import pressure as tire_pressure

    vehicle = _vehicle(vehicle_yaml)
    if model == "axle" and tire_pressure.pressures_differ(vehicle, condition or "road"):
        raise InputError("--pressure-kpa-left/--pressure-kpa-right: the two tires roll at "
                         "different rates, so the axle has no periodic steady state for "
                         f"--method {method}; use --method time, or the drifting axle's "
                         "envelope (nibble_drake.analysis.linear.vehicle.drifting)")
    vlm = linear_model(vehicle_yaml, model, float(speed_mph), condition, friction)
    forces = {}
    for side in vlm.sides:
        nu = nonuniformity.get(side)
        if nu is None or nu == Nonuniformity():
            continue
        omega = vlm.speed / tire_pressure.rolling_radius(vehicle, side, vlm.condition)
        if nu == Nonuniformity(rim_mass=nu.rim_mass, rim_angle=nu.rim_angle):
            forces[side] = vr.rim_weight_phasor(mass_kg=nu.rim_mass, omega=omega,
                                                rim_radius=vehicle.tire.rim_radius,
                                                angle_rad=nu.rim_angle)
        else:
            forces[side] = vl.blocked_hub_force(vlm.vehicle_model, side, nu)
    u = vr.input_vector(vlm, forces)
    r = vr.order1(vlm, u, method=method)
    lin = vlm.base

    def out(name):
        return r.outputs[lin.output_index(name)]

    t1h = out("hub_force_x") + u[lin.input_index("hub_fore_aft_force")]
    r1h = out("hub_force_z") + u[lin.input_index("hub_vertical_force")]
    growth = r.growth_rate()
    return {"sw_accel_order1_dps2": r.sw_accel_dps2,
            "tie_rod_force_order1_N": float(abs(out("tie_rod_force"))),
            "t1h_N": float(abs(t1h)), "r1h_N": float(abs(r1h)),
            "growth_rate_per_s": growth, "stable": bool(growth < 1e-6)}


def check_method(method):
    """Raise InputError unless ``method`` can run in this build."""
    if method not in METHODS:
        raise InputError(f"--method: expected one of {', '.join(METHODS)}, got {method!r}")
    if method != "time" and importlib.util.find_spec(
            "nibble_drake.analysis.linear.vehicle") is None:
        raise InputError(f"--method {method}: the linear/periodic solver is not in this "
                         "build; --method time runs the time domain")


def speed_case(*, speed_mph, imbalance_g, vehicle_yaml, model="axle", method="time",
               friction=None, condition="road", duration_s=4.0, accuracy=1e-5,
               imbalance_angle_deg=0.0, imbalance_phase_rad=None, right_imbalance_g=0.0,
               right_imbalance_angle_deg=0.0, runout_m=0.0, runout_phase_rad=0.0,
               leaf="compiled"):
    """Order-1 responses of the vehicle at one speed with wheel weights on the rims.

    Args:
        speed_mph: road speed, mph. imbalance_g: left wheel weight at R_H, g.
        vehicle_yaml: the vehicle as YAML text (merged over the built-in F-150).
        model: "corner" or "axle". method: "time", "periodic" or "linear".
        friction: iwan|thesis|linear (default the vehicle file's).
        condition: road|shop. duration_s, accuracy: time-domain run settings.
        imbalance_angle_deg / imbalance_phase_rad: angle of the left weight
            (the phase in rad wins when given, as drawn by population studies).
        right_imbalance_g, right_imbalance_angle_deg: the right wheel (axle).
        runout_m, runout_phase_rad: left radial run-out.
        leaf: time domain: "compiled" (default) or "python" leaf systems.

    Returns:
        dict: ``sw_accel_deg_s2`` (= ``sw_accel_order1_dps2``, the study response),
        ``tie_rod_force_order1_N``, ``t1h_N``, ``r1h_N``, ``wall_time_s``; for the
        periodic and linear methods also ``growth_rate_per_s`` (1/s, the largest real
        part of the linear model's eigenvalues at the solution) and ``stable`` (False:
        the model oscillates by itself there, the forced steady state is not reached);
        for a drifting axle (time domain, unequal tire pressures) also ``beat_hz``,
        ``beat_hz_expected`` and ``sw_accel_envelope_max_dps2`` / ``_min_dps2`` (the order-1
        keys then average over the beat).
    """
    check_method(method)
    vehicle = _vehicle(vehicle_yaml)
    left_angle = (imbalance_phase_rad if imbalance_phase_rad is not None
                  else units.deg_to_rad(imbalance_angle_deg))
    nu = {"left": Nonuniformity(rim_mass=units.g_to_kg(imbalance_g), rim_angle=left_angle,
                                runout_amplitude=runout_m, runout_angle=runout_phase_rad),
          "right": Nonuniformity(rim_mass=units.g_to_kg(right_imbalance_g),
                                 rim_angle=units.deg_to_rad(right_imbalance_angle_deg))}
    speed = units.mph_to_mps(speed_mph)
    if method == "time":
        from nibble_drake.analysis.time_domain.vehicle_run import simulate_vehicle

        s = simulate_vehicle(vehicle, model=model, speed=speed, condition=condition,
                             friction=friction, nonuniformity=nu, duration=duration_s,
                             accuracy=accuracy, leaf=leaf).summary
    else:
        start = time.perf_counter()
        s = _order1(vehicle_yaml, model=model, speed_mph=speed_mph, condition=condition,
                    friction=friction, method=method, nonuniformity=nu)
        s["wall_time_s"] = time.perf_counter() - start
    out = {"sw_accel_deg_s2": float(s["sw_accel_order1_dps2"]),
           "sw_accel_order1_dps2": float(s["sw_accel_order1_dps2"]),
           "tie_rod_force_order1_N": float(s["tie_rod_force_order1_N"]),
           "t1h_N": float(s.get("t1h_N", math.nan)), "r1h_N": float(s.get("r1h_N", math.nan)),
           "wall_time_s": float(s.get("wall_time_s", 0.0))}
    if s.get("beat"):  # a drifting axle (tires at different pressures): its beat
        out["beat_hz"] = float(s["beat"]["frequency_hz"])
        out["beat_hz_expected"] = float(s["beat_hz_expected"])
        out["sw_accel_envelope_max_dps2"] = float(s["beat"]["envelope_max_dps2"])
        out["sw_accel_envelope_min_dps2"] = float(s["beat"]["envelope_min_dps2"])
    if "stable" in s:  # linear / periodic: the stability of the computed steady state
        out["growth_rate_per_s"] = float(s["growth_rate_per_s"])
        out["stable"] = bool(s["stable"])
    return out
