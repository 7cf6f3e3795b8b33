"""Steering system and modal-test rig: conversion, mesh constraint, statics, linearisation
against the time domain, energy in free decay, convergence under accuracy."""

import dataclasses as dc
import math

import numpy as np
import pytest
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from nibble_drake.diagrams.steering_rig import (
    HarmonicProjector,
    RigSimulator,
    Shaker,
    SweepSettings,
    build_steering_rig,
    linear_resonance_hz,
    peak_of,
    sweep,
)
from nibble_drake.params import ThesisFrictionParams
from nibble_drake.systems.friction import JenkinsBank, ThesisMeshFriction, iwan_bank
from nibble_drake.systems.steering import Steering
from nibble_drake.units import LBF_TO_N
from nibble_drake.vehicle import load_vehicle

VEHICLE = load_vehicle()


def test_every_system_and_rig_converts_to_autodiff():
    systems = [Steering(params=VEHICLE.steering), JenkinsBank(stiffness=[1.0, 2.0],
                                                               slip_force=[0.1, math.inf]),
               ThesisMeshFriction(params=ThesisFrictionParams(amplitude_source="parameter")),
               ThesisMeshFriction(params=ThesisFrictionParams(amplitude_source="estimator")),
               Shaker(), HarmonicProjector(n=3)]
    for s in systems:
        assert s.ToAutoDiffXd() is not None
    for model in ("iwan", "thesis", "linear"):
        rig = build_steering_rig(VEHICLE, friction_model=model)
        assert rig.diagram.ToAutoDiffXd().num_continuous_states() == \
            rig.diagram.num_continuous_states()


def test_state_outputs_have_no_feedthrough():
    s = Steering(params=VEHICLE.steering)
    for name in ("rack_state", "housing_state", "pinion_state", "steering_wheel_state",
                 "sw_angular_rate", "rack_housing_relative_state"):
        port = s.GetOutputPort(name)
        for i in range(s.num_input_ports()):
            assert not s.HasDirectFeedthrough(i, port.get_index()), name
    # Accelerations do feed through (the wheel's only from its friction torque).
    assert s.HasDirectFeedthrough(s.GetInputPort("tie_rod_force").get_index(),
                                  s.GetOutputPort("rack_acceleration").get_index())
    assert s.HasDirectFeedthrough(s.GetInputPort("rack_pinion_friction_torque").get_index(),
                                  s.GetOutputPort("sw_angular_acceleration").get_index())


def test_ideal_mesh_constraint_and_mesh_force():
    p = VEHICLE.steering
    s = Steering(params=p)
    ctx = s.CreateDefaultContext()
    x = np.array([2e-4, -1e-6, 0.03, 0.01, -2e-4, 0.8])
    ctx.SetContinuousState(x)
    s.GetInputPort("tie_rod_force").FixValue(ctx, [50.0])
    s.GetInputPort("rack_housing_friction_force").FixValue(ctx, [3.0])
    s.GetInputPort("rack_pinion_friction_torque").FixValue(ctx, [0.2])
    rp = p.pinion_radius
    theta_p, omega_p = s.GetOutputPort("pinion_state").Eval(ctx)
    assert theta_p == pytest.approx(x[0] / rp) and omega_p == pytest.approx(x[3] / rp)
    # Eq. 5.10 with the pinion's own acceleration from the rack's (theta_p'' = x''/r_p).
    xdd = s.GetOutputPort("rack_acceleration").Eval(ctx)[0]
    w, wd = x[2] - x[0] / rp, x[5] - x[3] / rp
    c = p.torsion_bar_damping + p.column_damping
    f_p = (p.pinion_inertia * xdd / rp - c * wd - p.torsion_bar_stiffness * w) / rp
    assert s.GetOutputPort("mesh_force").Eval(ctx)[0] == pytest.approx(f_p, rel=1e-12)
    # Eq. 5.8 with that F_p (the rack alone, without the pinion inertia).
    rack = (50.0 - 3.0 - p.hydraulic_damping * (x[3] - x[4]) - p.assist_rate * w - f_p) / \
        p.rack_mass
    assert xdd == pytest.approx(rack, rel=1e-9)
    # Eq. 5.11.
    thdd = (c * (omega_p - x[5]) + p.torsion_bar_stiffness * (theta_p - x[2])
            - p.column_mount_stiffness * x[2] - p.column_bearing_damping * x[5] - 0.2) / \
        p.sw_inertia
    assert s.GetOutputPort("sw_angular_acceleration").Eval(ctx)[0] == pytest.approx(thdd)


def test_static_deflection_under_constant_force():
    # Hand statics of eq. 5.8-5.11 (friction stuck: springs k_rh, k_rp) against a settled
    # simulation of the rig's steering with linear friction.
    p = dc.replace(VEHICLE.steering, column_bearing_damping=0.5)  # settle quickly
    v = dc.replace(VEHICLE, steering=p)
    F = 40.0
    b = DiagramBuilder()
    from nibble_drake.systems.friction import add_steering_friction

    st = b.AddSystem(Steering(params=p))
    src = b.AddSystem(ConstantVectorSource([F]))
    b.Connect(src.get_output_port(), st.GetInputPort("tie_rod_force"))
    add_steering_friction(b, st, v, model="linear")
    d = b.Build()
    sim = Simulator(d)
    ApplySimulatorConfig(SimulatorConfig(integration_scheme="runge_kutta3", accuracy=1e-8), sim)
    sim.AdvanceTo(4.0)
    got = st.GetOutputPort("state").Eval(st.GetMyContextFromRoot(sim.get_context()))[:3]
    rp, kt, B = p.pinion_radius, p.torsion_bar_stiffness, p.assist_rate
    k_rh = v.friction.iwan.rack_housing_stiffness
    k_rp = float(np.sum(iwan_bank(v.friction.iwan)[0]))
    # Unknowns x, y, theta; windup w = theta - x / r_p.
    A = np.array([
        [k_rh - B / rp + kt / rp**2, -k_rh, B - kt / rp],          # rack
        [-k_rh + B / rp, k_rh + p.housing_stiffness, -B],          # housing
        [-kt / rp, 0.0, kt + p.column_mount_stiffness + k_rp],     # wheel
    ])
    want = np.linalg.solve(A, [F, 0.0, 0.0])
    assert got == pytest.approx(want, rel=1e-3, abs=1e-11)


def test_thesis_check_linearised_15_lbf():
    # The thesis option at 15 lbf: eq. 5.7 stiffness, the wheel resonance the thesis reports.
    f = linear_resonance_hz(VEHICLE, friction_model="thesis", force_amplitude_n=15 * LBF_TO_N)
    assert 13.6 <= f <= 14.2


def test_linearised_rig_matches_small_amplitude_time_domain():
    f_lin = linear_resonance_hz(VEHICLE)  # friction stuck
    # A 0.2 Hz grid deliberately not centred on f_lin (offset 0.05 Hz), so the parabolic
    # vertex through the top three points is not pulled onto f_lin by construction.
    grid = f_lin + np.array([-0.35, -0.15, 0.05, 0.25, 0.45])
    r = sweep(VEHICLE, grid, force_amplitude_n=0.002 * LBF_TO_N, friction_model="iwan",
              settings=SweepSettings(first_settle_periods=40, settle_periods=20,
                                     block_periods=8))
    f_td, _ = peak_of(grid, r["sw_accel_amplitude"])  # parabolic peak, between grid points
    # measured f_td - f_lin = +0.0066 Hz (+0.03 %; +0.0032 Hz on the centred grid);
    # tolerance 0.03 Hz, under a sixth of the 0.2 Hz grid step
    assert f_td == pytest.approx(f_lin, abs=0.03)
    assert 0 < np.argmax(r["sw_accel_amplitude"]) < grid.size - 1  # a real peak


def _free_decay(vehicle, theta0, t_end, accuracy):
    rig = build_steering_rig(vehicle, friction_model="iwan", force_amplitude_n=0.0,
                             with_projector=False)
    sim = Simulator(rig.diagram)
    ApplySimulatorConfig(SimulatorConfig(integration_scheme="runge_kutta3", accuracy=accuracy,
                                         max_step_size=2e-4), sim)
    ctx = sim.get_mutable_context()
    st_ctx = rig.steering.GetMyMutableContextFromRoot(ctx)
    st_ctx.get_mutable_continuous_state_vector().SetAtIndex(2, theta0)
    # Start from rest with the wheel held: the mesh element stretched by theta0 (its
    # elements saturated at their slip force, the residual spring linear).
    rp = rig.friction["rack_pinion"]
    k, f = iwan_bank(vehicle.friction.iwan)
    z0 = np.where(np.isfinite(f), np.minimum(theta0, f / k), theta0)
    rp.GetMyMutableContextFromRoot(ctx).get_mutable_continuous_state_vector().SetFromVector(z0)
    # Rack and housing where the wheel's torsion bar leaves them is not rest; keep them 0:
    # the energy bookkeeping below holds for any initial state.
    systems = [rig.steering, rig.friction["rack_housing"], rp]

    def energy():
        e = rig.steering.GetOutputPort("energy").Eval(rig.steering.GetMyContextFromRoot(ctx))[0]
        for s in systems[1:]:
            e += s.GetOutputPort("elastic_energy").Eval(s.GetMyContextFromRoot(ctx))[0]
        return e

    def loss_rate():
        pw = rig.steering.GetOutputPort("power").Eval(rig.steering.GetMyContextFromRoot(ctx))
        r = pw[0] - pw[1]  # viscous dissipation minus assist input
        for s in systems[1:]:
            r += s.GetOutputPort("dissipation_rate").Eval(s.GetMyContextFromRoot(ctx))[0]
        return r

    ts = np.linspace(0.0, t_end, 1501)
    es, ls = [], []
    sim.Initialize()
    for t in ts:
        sim.AdvanceTo(t)
        es.append(energy())
        ls.append(loss_rate())
    return ts, np.array(es), np.array(ls)


def test_free_decay_loses_energy_as_the_elements_dissipate():
    ts, e, loss = _free_decay(VEHICLE, 2e-3, 0.3, 1e-7)
    assert e[-1] < 0.2 * e[0]
    # Monotone: energy never rises by more than integration noise.
    assert np.max(np.diff(e)) <= 1e-6 * e[0]
    # Balance: the energy lost equals the dissipation integrated from the elements.
    dissipated = np.concatenate([[0.0], np.cumsum(0.5 * (loss[1:] + loss[:-1]) * np.diff(ts))])
    assert e[0] - e[-1] == pytest.approx(dissipated[-1], rel=0.01)
    assert np.all(loss >= -1e-9 * e[0] * 1e3)


def test_amplitude_converges_as_accuracy_tightens():
    force = 15 * LBF_TO_N
    amps = []
    for acc in (1e-3, 1e-4, 1e-5):
        rig = build_steering_rig(VEHICLE, friction_model="iwan", force_amplitude_n=force)
        sim = RigSimulator(rig, SweepSettings(accuracy=acc, first_settle_periods=20,
                                              tolerance=1e-4, max_blocks=6))
        amps.append(sim.measure(14.0, force)["amplitude"][0])
    d1, d2 = abs(amps[0] - amps[2]), abs(amps[1] - amps[2])
    assert d2 <= d1 + 1e-3 * amps[2]
    assert d2 / amps[2] < 5e-3
