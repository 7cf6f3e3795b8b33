"""Identification of the ``iwan`` steering friction against the measured law eq. 5.6.

Model: the steering modal-test rig's describing-function response of
:mod:`~nibble_drake.analysis.identification.rig_response` (the Iwan element on the
steering wheel, first-harmonic balance, upper branch, resonance at the largest
steering-wheel acceleration).

The fit minimises the largest |f_model - f_eq5.6| over the measured range (2-20 lbf) by
differential evolution (seeded, reproducible) over the stiffnesses of the discrete Iwan
element's Jenkins elements (fixed log-spaced slip grid), its residual stiffness and the
column-bearing viscous damping; the breakaway stays within a factor 2 of 0.452 N m. Rerun:

    python -m nibble_drake.analysis.identification.identify_steering [--json] [--verify]
        [--rig vehicle]

``--verify`` checks the fitted element in the time domain (the ``backbone`` command's
method) at a few force levels. ``--rig vehicle`` fits on the other reading of the modal
test (:class:`VehicleRig`: the far knuckle on its tie rod); docs/decisions.md "Which modal
test eq. 5.6 describes".
"""

import argparse
import dataclasses as dc
import json
import math
import sys

import numpy as np

from nibble_drake.analysis.identification.rig_response import (
    _parabolic_peak,
    _upper_branch,
    df_resonance_hz,
    df_response,
)
from nibble_drake.errors import InputError
from nibble_drake.systems.friction import (
    bank_complex_stiffness,
    empirical_resonance_hz,
    iwan_bank,
    iwan_summary,
)
from nibble_drake.units import LBF_TO_N

FIT_FORCES_LBF = tuple(float(f) for f in range(2, 21, 2))
BREAKAWAY_BOUNDS_NM = (0.452 / 2, 0.452 * 2)  # the thesis's f_sc within a factor 2


RIGS = ("steering", "vehicle")
"""Models of the modal test the fit can use: ``steering`` (the steering isolated, both
tie rods off their knuckles: the thesis's reading, the default) and ``vehicle`` (only the
shaker's tie rod off its knuckle, the other still on its knuckle, the car standing: the
letter of Appendix D, "the outer tie rod ball joint, which was removed from the steering
knuckle")."""


@dc.dataclass(frozen=True)
class VehicleRig:
    """The Appendix D modal test on the linearised vehicle, reduced to the Iwan contact.

    The one-corner model standing on the ground (speed 0), its knuckle on the tie rod and
    the rack's other end free (the shaker's end: the outer tie-rod end off its knuckle,
    ``steering.other_side_stiffness`` ~ 0), shaker force on the rack (``shaker_force``),
    rack-housing element stuck. Per frequency of ``frequencies_hz``: ``z0`` the contact's
    deflection (steering-wheel angle, rad/N) and ``y0`` the steering-wheel acceleration
    (rad/s^2/N) per unit shaker force with the contact at its stuck stiffness ``k0``
    (N m/rad); ``g`` the deflection and ``h`` the acceleration per unit extra contact
    torque. With the contact at a complex stiffness K the response is exact (rank one):
    ``z = z0 F / (1 - g (K - k0))``, ``y = y0 F + h (K - k0) z``. The rig is built with
    the column-bearing damping C_b2 at zero: it acts on the same coordinate (the wheel
    against ground), so :meth:`response` adds it to the contact as ``i omega C_b2``.
    """

    frequencies_hz: np.ndarray
    z0: np.ndarray
    g: np.ndarray
    y0: np.ndarray
    h: np.ndarray
    k0: float

    @classmethod
    def build(cls, vehicle, frequencies_hz):
        """Linearise the rig (about 1 s) and reduce it on ``frequencies_hz`` (Hz)."""
        no_cb2 = dc.replace(vehicle, steering=dc.replace(vehicle.steering,
                                                        column_bearing_damping=0.0))
        vlm = rig_linear_model(no_cb2, "vehicle", inputs=["shaker_force"],
                               outputs=["sw_accel"])
        lin, c = vlm.base, vlm.contacts["rack_pinion"]
        i, k0 = c.state_index, c.stuck_stiffness
        b_f, d_f = lin.A[:, i] / k0, lin.C[:, i] / k0
        o = lin.output_index("sw_accel")
        u = np.zeros(len(lin.input_names))
        u[lin.input_index("shaker_force")] = 1.0
        f = np.asarray(frequencies_hz, dtype=float)
        rows = []
        eye = np.eye(lin.A.shape[0])
        for fk in f:
            S = np.linalg.solve(2j * math.pi * fk * eye - lin.A,
                                np.column_stack([lin.B @ u, b_f]))
            rows.append((S[i, 0], S[i, 1], lin.C[o] @ S[:, 0] + lin.D[o] @ u,
                         lin.C[o] @ S[:, 1] + d_f[o]))
        z0, g, y0, h = (np.array(col) for col in zip(*rows, strict=True))
        return cls(frequencies_hz=f, z0=z0, g=g, y0=y0, h=h, k0=float(k0))

    def response(self, iwan, force_n, *, column_damping, amplitudes=None):
        """Upper-branch describing-function response, as :func:`df_response`.

        Args:
            iwan: :class:`~nibble_drake.params.IwanFrictionParams`.
            force_n: shaker force amplitude(s), N.
            column_damping: the column-bearing viscous damping C_b2, N m s/rad.
            amplitudes: steering-wheel angle grid to solve on, rad.
        """
        A = np.geomspace(1e-7, 0.2, 700) if amplitudes is None else np.asarray(amplitudes)
        k, fs = iwan_bank(iwan)
        w = 2 * math.pi * self.frequencies_hz
        dk = (bank_complex_stiffness(A, k, fs, n=iwan.smoothing_exponent)[None, :]
              + 1j * w[:, None] * column_damping - self.k0)
        need = A[None, :] * np.abs(1 - self.g[:, None] * dk) / np.abs(self.z0[:, None])
        forces = np.atleast_1d(np.asarray(force_n, dtype=float))
        theta = np.full((forces.size, self.frequencies_hz.size), np.nan)
        acc = np.full_like(theta, np.nan)
        rows = np.arange(self.frequencies_hz.size)
        for m, F in enumerate(forces):
            has, j, t = _upper_branch(need - F)
            kk = dk[rows, j] + t * (dk[rows, j + 1] - dk[rows, j])
            z = F * self.z0 / (1 - self.g * kk)
            theta[m] = np.where(has, np.abs(z), np.nan)
            acc[m] = np.where(has, np.abs(F * self.y0 + self.h * kk * z), np.nan)
        return theta, acc


FREE_RACK_END = 1e-6
"""N/m: the far tie rod's end off its knuckle (a zero would mean "derive the far side")."""

FREE_TIE_ROD = 1e-6
"""N/m: the near tie rod's axial stiffness with its outer joint off the knuckle (rig
``steering``: the knuckle no longer holds the rack)."""


def rig_vehicle(vehicle, rig):
    """The vehicle as the modal test ``rig`` (:data:`RIGS`) holds it, for the one-corner
    model standing on the ground: the rack's far end free (the shaker's tie rod off its
    knuckle: ``steering.other_side_stiffness`` = :data:`FREE_RACK_END`), and for
    ``steering`` the corner's own tie rod off its knuckle too (``tie_rod_stiffness`` =
    :data:`FREE_TIE_ROD`, no tie-rod damping): the steering isolated."""
    if rig not in RIGS:
        raise InputError(f"rig: expected one of {', '.join(RIGS)}, got {rig!r}")
    out = dc.replace(vehicle, steering=dc.replace(vehicle.steering,
                                                  other_side_stiffness=FREE_RACK_END))
    if rig == "steering":
        out = dc.replace(out, suspension=dc.replace(out.suspension,
                                                    tie_rod_stiffness=FREE_TIE_ROD,
                                                    tie_rod_damping=0.0))
    return out


def rig_linear_model(vehicle, rig, *, inputs=None, outputs=None, friction_model="iwan"):
    """The linearised modal-test rig (a
    :class:`~nibble_drake.analysis.linear.vehicle.VehicleLinearModel`): the one-corner model
    of :func:`rig_vehicle` at speed 0 on the road, the shaker force on the rack
    (``shaker_force`` = ``tie_rod_force`` input). For ``steering`` its steering block is
    the isolated steering of :func:`~.rig_response.df_response` (tested equal to 1e-10),
    for ``vehicle`` the model :class:`VehicleRig` reduces. The gap diagnosis's forward
    model of a modal run is this model (docs/gap.md), so the identification and the
    diagnosis share one nominal."""
    from nibble_drake.analysis.linear.vehicle import linearize_vehicle

    return linearize_vehicle(rig_vehicle(vehicle, rig), model="corner", speed=0.0,
                             condition="road", friction_model=friction_model,
                             inputs=inputs, outputs=outputs)


def steering_rig_amplitude(vehicle, force_n, frequency_hz):
    """The Iwan contact's amplitude (steering-wheel angle, rad) on the ``steering`` rig at a
    shaker force amplitude (N) and frequency (Hz): the upper branch of the identification's
    describing-function balance (:func:`~.rig_response.df_response`), the rack-housing
    element stuck. NaN when the amplitude grid holds no solution."""
    theta, _ = df_response(vehicle, float(force_n), [float(frequency_hz)])
    return float(theta[0, 0])



def loss_factor(iwan, amplitudes):
    """Loss factor eta = Im k_eq / Re k_eq of the Iwan contact (bank + residual spring) and
    the energy it dissipates per cycle, pi Im(k_eq) A^2 (J), at wheel-angle amplitudes (rad).
    """
    A = np.asarray(amplitudes, dtype=float)
    k, fs = iwan_bank(iwan)
    ke = bank_complex_stiffness(A, k, fs, n=iwan.smoothing_exponent)
    return ke.imag / ke.real, math.pi * ke.imag * A**2, ke.real


def _params_from(x, vehicle):
    """A vehicle with the fitted Iwan element stiffnesses and column-bearing damping."""
    slip = np.asarray(vehicle.friction.iwan.element_slip, dtype=float)
    n = slip.size
    k = np.asarray(x[:n], dtype=float)
    iw = dc.replace(vehicle.friction.iwan, form="discrete",
                    element_stiffness=[float(v) for v in k],
                    stiffness=float(np.sum(k)), breakaway=float(np.dot(k, slip)),
                    residual_stiffness=float(x[n]))
    return dc.replace(vehicle, friction=dc.replace(vehicle.friction, iwan=iw),
                      steering=dc.replace(vehicle.steering, column_bearing_damping=float(x[n + 1])))


def identify(vehicle, *, forces_lbf=FIT_FORCES_LBF, seed=3, maxiter=150, popsize=10,
             workers=1, rig="steering"):
    """Fit the discrete Iwan element to eq. 5.6; returns a dict with the fitted values.

    Unknowns: the stiffness of each Jenkins element at the vehicle file's slip grid
    ``friction.iwan.element_slip`` (0-800 N m/rad each), the residual stiffness (0-900 N
    m/rad) and the column-bearing viscous damping C_b2 (0-0.89 N m s/rad: T5.1's 0.89 is an
    equivalent viscous value of the column with its friction; with the friction explicit
    only a residual remains, which the fit finds). The breakaway sum(k_i phi_i) is kept
    within a factor 2 of the thesis's 0.452 N m by a penalty. Objective: the largest
    |f_model - f_eq5.6| over the forces plus 0.1 x the RMS error. Deterministic per seed.

    ``rig`` (:data:`RIGS`): the model of the modal test the law is fitted on, the isolated
    steering (default) or :class:`VehicleRig` (the far knuckle on its tie rod).
    """
    if rig not in RIGS:
        raise InputError(f"--rig: expected one of {', '.join(RIGS)}, got {rig!r}")
    from scipy.optimize import differential_evolution

    forces = np.asarray(forces_lbf, dtype=float)
    target = empirical_resonance_hz(forces * LBF_TO_N, vehicle.friction.thesis)
    f_grid = np.arange(4.0, 30.0, 0.1)
    slip = np.asarray(vehicle.friction.iwan.element_slip, dtype=float)
    n = slip.size
    vrig = VehicleRig.build(vehicle, f_grid) if rig == "vehicle" else None

    def accel(v, amplitudes):
        if vrig is None:
            return df_response(v, forces * LBF_TO_N, f_grid, amplitudes=amplitudes)[1]
        return vrig.response(v.friction.iwan, forces * LBF_TO_N, amplitudes=amplitudes,
                             column_damping=v.steering.column_bearing_damping)[1]

    def cost(x):
        breakaway = float(np.dot(x[:n], slip))
        lo, hi = BREAKAWAY_BOUNDS_NM
        penalty = 10.0 * (max(0.0, lo - breakaway) + max(0.0, breakaway - hi)) / lo
        acc = accel(_params_from(x, vehicle), np.geomspace(1e-7, 0.2, 300))
        if not np.all(np.isfinite(np.nanmax(acc, axis=1))):
            return 1e3
        peaks = np.array([_parabolic_peak(f_grid, row) for row in acc])
        err = np.abs(peaks - target)
        return float(err.max() + 0.1 * np.sqrt(np.mean(err**2)) + penalty)

    bounds = [(0.0, 800.0)] * n + [(0.0, 900.0), (0.0, 0.89)]
    res = differential_evolution(cost, bounds, seed=seed, maxiter=maxiter, popsize=popsize,
                                 tol=1e-8, polish=False, workers=workers,
                                 updating="deferred" if workers != 1 else "immediate")
    fitted = _params_from(res.x, vehicle)
    if vrig is None:
        peaks = df_resonance_hz(fitted, forces * LBF_TO_N)
    else:
        peaks = np.array([_parabolic_peak(f_grid, row) for row in accel(fitted, None)])
    summary = iwan_summary(fitted.friction.iwan)
    return {
        "iwan": dc.asdict(fitted.friction.iwan),
        "column_bearing_damping": fitted.steering.column_bearing_damping,
        "stuck_stiffness_nm_per_rad": summary["stuck_stiffness"],
        "breakaway_nm": summary["breakaway"],
        "forces_lbf": forces,
        "df_resonance_hz": peaks,
        "empirical_hz": target,
        "df_max_abs_error_hz": float(np.max(np.abs(peaks - target))),
        "rig": rig,
        "method": f"differential evolution on the describing-function {rig} rig, seed "
                  f"{seed}, peak of SW acceleration",
    }


def main(argv=None):
    """Rerun the identification; print the fitted values (and optionally verify them)."""
    ap = argparse.ArgumentParser(
        prog="python -m nibble_drake.analysis.identification.identify_steering",
        description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.add_argument("--verify", action="store_true",
                    help="check the fit in the time domain at 2, 8, 14, 20 lbf")
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--jobs", type=int, default=1, help="processes for the search")
    ap.add_argument("--rig", choices=RIGS, default="steering",
                    help="model of the modal test: the steering isolated (default) or the "
                         "vehicle with the far knuckle on its tie rod")
    args = ap.parse_args(argv)
    result = run(seed=args.seed, verify=args.verify, workers=args.jobs, rig=args.rig)
    if args.json:
        print(json.dumps(result))
    else:
        for k, v in result.items():
            print(f"{k}: {v}")
    return 0


def run(*, seed=3, verify=False, vehicle=None, workers=1, rig="steering"):
    """Identification (and optional time-domain check) as a JSON-able dict."""
    from nibble_drake.vehicle import load_vehicle

    if verify and rig != "steering":
        raise InputError(f"--verify: the time-domain check runs on the steering rig; got "
                         f"--rig {rig}")
    vehicle = load_vehicle() if vehicle is None else vehicle
    r = identify(vehicle, seed=seed, workers=workers, rig=rig)
    out = {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in r.items()}
    iw = r["iwan"]
    out["yaml"] = {"friction.iwan": {k: iw[k] for k in ("element_stiffness", "stiffness",
                                                        "breakaway", "residual_stiffness")},
                   "steering": {"column_bearing_damping": r["column_bearing_damping"]}}
    fitted_iwan = dc.replace(vehicle.friction.iwan, form="discrete",
                             element_stiffness=iw["element_stiffness"],
                             stiffness=iw["stiffness"], breakaway=iw["breakaway"],
                             residual_stiffness=iw["residual_stiffness"])
    amps = np.geomspace(1e-5, 1e-2, 13)
    eta, energy, k_re = loss_factor(fitted_iwan, amps)
    out["loss_factor_vs_amplitude"] = {"sw_angle_amplitude_rad": amps.tolist(),
                                       "loss_factor": eta.tolist(),
                                       "energy_per_cycle_j": energy.tolist(),
                                       "secant_stiffness_nm_per_rad": k_re.tolist()}
    if verify:
        from nibble_drake.analysis.identification.backbone import time_domain_resonance

        fitted = dc.replace(
            vehicle,
            friction=dc.replace(vehicle.friction, iwan=dc.replace(
                vehicle.friction.iwan, **out["yaml"]["friction.iwan"])),
            steering=dc.replace(vehicle.steering,
                                column_bearing_damping=r["column_bearing_damping"]))
        check = [2.0, 8.0, 14.0, 20.0]
        td = [time_domain_resonance(fitted, F * LBF_TO_N, friction_model="iwan")["resonance_hz"]
              for F in check]
        emp = empirical_resonance_hz(np.array(check) * LBF_TO_N, vehicle.friction.thesis)
        out["verify"] = {"force_lbf": check, "time_domain_hz": td, "empirical_hz": emp.tolist()}
    return out


if __name__ == "__main__":
    sys.exit(main())
