"""A measured run's tire pressures in the vehicle the forward model predicts it with.

A run may state each front tire's cold inflation pressure (``tire_pressure_kpa`` in its
metadata, ``Run.tire_pressure`` in Pa, docs/measured-data.md section 2); the forward model
then takes the vehicle with those pressures (``tire.inflation_pressure``: stiffness,
cornering and rolling radius per side by the laws of
:mod:`nibble_drake.systems.tire.pressure`). Units: Pa.
"""

import dataclasses as dc

from nibble_drake.errors import InputError

__all__ = ["pressured_vehicle", "vehicle_at_run_pressures"]


def vehicle_at_run_pressures(vehicle, run):
    """``vehicle`` with the run's front-tire pressures (``run.tire_pressure``, Pa, from the
    metadata's ``tire_pressure_kpa``) in ``tire.inflation_pressure``; ``vehicle`` itself
    when the run states none. InputError naming the run when the vehicle's pressure laws
    refuse them (0.3-2 x ``tire.reference_pressure``)."""
    pressure = getattr(run, "tire_pressure", None)
    if not pressure:
        return vehicle
    from nibble_drake.vehicle import pressure_law_errors

    tire = vehicle.tire
    changed = dc.replace(tire, inflation_pressure=dc.replace(
        tire.inflation_pressure, left=float(pressure["left"]), right=float(pressure["right"])))
    errors = pressure_law_errors(changed)
    if errors:
        raise InputError(f"{run.source or run.name}: tire_pressure_kpa: {errors[0]}")
    return dc.replace(vehicle, tire=changed)



def pressured_vehicle(cache, vehicle, run):
    """:func:`vehicle_at_run_pressures`, one object per (vehicle, pressure pair) kept in
    ``cache`` (a dict), so the forward model's linearisation caches (keyed by the vehicle)
    keep hitting; ``vehicle`` itself when the run states no pressures."""
    pressure = getattr(run, "tire_pressure", None)
    if not pressure:
        return vehicle
    key = (id(vehicle), float(pressure["left"]), float(pressure["right"]))
    hit = cache.get(key)
    if hit is None or hit[0] is not vehicle:
        hit = cache[key] = (vehicle, vehicle_at_run_pressures(vehicle, run))
    return hit[1]
