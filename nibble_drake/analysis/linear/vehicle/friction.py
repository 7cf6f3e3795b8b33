"""The vehicle's friction contacts in its linear model, and their describing functions.

**Friction.** The linearisation is done on the ``linear`` friction build (each contact a
stuck spring whose state z is its elastic deflection, force ``k z``, ``z' = v``: the
small-amplitude state of the Iwan bank and of the rack-housing Jenkins element, whose
stuck stiffnesses are the same). At a finite amplitude each contact is replaced by its
describing function: the complex stiffness ``K(a) = k_eq + j d/a`` of the vehicle's
nonlinear element (the Iwan bank / Jenkins element with its Bouc-Wen smoothing,
:func:`~nibble_drake.systems.friction.bank_complex_stiffness`) at the contact's
displacement amplitude a. In state space this is the exact substitution
``k z -> k_eq z + c_eq z'`` with ``c_eq = Im K / omega`` (the force enters the model
only through ``k z``, so ``d xdot / dF = A[:, z] / k``). FRFs use ``K`` at each
frequency; modes use ``c_eq`` at a reference frequency (the wheel frequency).

The thesis friction (``friction_model="thesis"``) is the same substitution with the
rack-pinion contact the eq. 5.7 spring ``k_mesh2(F_TR)`` (:class:`ThesisMeshStiffness`)
plus the option's extra viscous column damping; its describing function takes F_TR, the
first-harmonic amplitude of the net tie-rod force on the rack (output ``rack_force``, the
signal of the time-domain element's estimator), not its own deflection. The estimator's
filter states are not in the model: at the unloaded operating point they do not feed back
(docs/analysis.md).
"""

import dataclasses as dc
import math

import numpy as np

from nibble_drake.errors import InputError
from nibble_drake.params import ThesisFrictionParams
from nibble_drake.systems.friction import (
    bank_complex_stiffness,
    empirical_resonance_hz,
    iwan_bank,
    thesis_mesh_stiffness,
)

FRICTION_MODELS = ("iwan", "thesis", "linear")
CONTACTS = ("rack_pinion", "rack_housing")
CONTACT_UNITS = {"rack_pinion": "rad", "rack_housing": "m"}

# --------------------------------------------------------------------- friction contacts
@dc.dataclass(frozen=True)
class ThesisMeshStiffness:
    """The thesis's rack-pinion element (eq. 5.6/5.7) as a function of the tie-rod force.

    ``k_mesh2(F) = (2 pi f_n(F))^2 I_sw`` (N m/rad), ``f_n = f0 exp(-decay F / lbf)``, F
    the first-harmonic amplitude of the net tie-rod force on the rack (N): the signal the
    time-domain element's estimator listens to (``rack_force`` of the suspension loads,
    :func:`~nibble_drake.diagrams.corner.build_vehicle_model`). Without its breakaway the
    element is a spring within a cycle (F varies only with the slow estimator), so its
    describing function is real; the option's extra viscous column damping is carried by
    the contact as ``viscous_damping``.
    """

    params: ThesisFrictionParams
    sw_inertia: float

    def __call__(self, force_amplitude):
        """N m/rad at a tie-rod force amplitude (N)."""
        return float(thesis_mesh_stiffness(float(force_amplitude), self.params,
                                           self.sw_inertia))

    def resonance_hz(self, force_amplitude):
        """Eq. 5.6: the rig's steering-wheel resonance f_n (Hz) at that amplitude."""
        return float(empirical_resonance_hz(float(force_amplitude), self.params))


@dc.dataclass
class FrictionContact:
    """One friction contact of the steering in the linear model.

    Attributes:
        name: "rack_pinion" (on the steering-wheel angle, rad) or "rack_housing" (on the
            rack-housing relative displacement, m).
        state_index: index of its deflection state z in the linear model.
        stuck_stiffness: k of the stuck spring in the linearised build (N m/rad or N/m).
        stiffness, slip_force: the vehicle's nonlinear element (Jenkins elements; an
            infinite slip force is a linear spring).
        smoothing_exponent: Bouc-Wen exponent of the elements (None: exact Jenkins).
        unit: "rad" or "m" (its deflection).
        law: a stiffness law ``k(amplitude)`` replacing the Jenkins bank (the thesis's
            :class:`ThesisMeshStiffness`), or None.
        amplitude_output: the output whose first-harmonic magnitude is the amplitude the
            describing function takes (``rack_force`` for the thesis element), or None:
            the contact's own deflection.
        viscous_damping: a viscous force ``c z'`` in parallel (N m s/rad or N s/m), on top
            of the describing function (the thesis option's extra column damping).
    """

    name: str
    state_index: int
    stuck_stiffness: float
    stiffness: np.ndarray
    slip_force: np.ndarray
    smoothing_exponent: float | None
    unit: str
    law: object = None
    amplitude_output: str | None = None
    viscous_damping: float = 0.0

    @property
    def amplitude_unit(self):
        """Unit of the amplitude the describing function takes (N for the thesis)."""
        return "N" if self.amplitude_output is not None else self.unit

    def complex_stiffness(self, amplitude):
        """Describing function K(a) (complex, N/m or N m/rad); the stuck value at a = 0."""
        a = float(amplitude)
        if self.law is not None:
            return complex(self.law(max(a, 0.0)))
        if not a > 0:
            return complex(np.sum(self.stiffness))
        return complex(bank_complex_stiffness(a, self.stiffness, self.slip_force,
                                              self.smoothing_exponent))


def _friction_banks(vehicle, model):
    """The nonlinear elements of each contact: name -> (k, f, n, extra), extra a dict of
    :class:`FrictionContact` fields (law, amplitude output, viscous damping) or {}.

    The linear build's springs (``friction="linear"``) have the stuck stiffnesses of the
    Iwan elements: ``sum(k)`` of the Iwan bank and ``rack_housing_stiffness``.
    """
    iw = vehicle.friction.iwan
    k, f = iwan_bank(iw)
    if model == "linear":
        return {"rack_pinion": (np.array([float(np.sum(k))]), np.array([math.inf]), None, {}),
                "rack_housing": (np.array([iw.rack_housing_stiffness]), np.array([math.inf]),
                                 None, {})}
    if model == "thesis":
        th = vehicle.friction.thesis
        if th.apply_rack_pinion_breakaway:
            raise InputError("friction.thesis.apply_rack_pinion_breakaway: the linear/"
                             "periodic analysis supports the thesis element as a spring "
                             "(false, the default), got true")
        st = vehicle.steering
        law = ThesisMeshStiffness(params=th, sw_inertia=st.sw_inertia)
        extra = {"law": law, "amplitude_output": "rack_force",
                 "viscous_damping": max(0.0, th.total_column_damping
                                        - st.column_bearing_damping)}
        k0 = law(0.0)
        rh = (np.array([th.rack_housing_stiffness]), np.array([th.rack_housing_breakaway]),
              th.smoothing_exponent, {})
        return {"rack_pinion": (np.array([k0]), np.array([math.inf]), None, extra),
                "rack_housing": rh}
    if model != "iwan":
        raise InputError(f"--friction: the linear/periodic analysis supports "
                         f"{', '.join(FRICTION_MODELS)}, got {model!r}")
    if iw.location != "mesh":
        raise InputError("friction.iwan.location: the linear/periodic analysis supports the "
                         f"mesh placement (eq. 5.11), got {iw.location!r}")
    n = iw.smoothing_exponent
    rh = (np.array([iw.rack_housing_stiffness]), np.array([iw.rack_housing_breakaway]), n, {})
    return {"rack_pinion": (k, f, n, {}), "rack_housing": rh}



def _contacts(vehicle, banks, lin):
    """The :class:`FrictionContact` of each bank on the ``linear`` build ``lin``."""
    # The build's stuck springs (the ``linear`` friction): the substitution's reference.
    build = _friction_banks(vehicle, "linear")
    contacts = {}
    for name, (k, f, n, extra) in banks.items():
        i = lin.state_layout[f"{name}_friction"][0]
        contacts[name] = FrictionContact(name=name, state_index=int(i),
                                         stuck_stiffness=float(np.sum(build[name][0])),
                                         stiffness=k, slip_force=f, smoothing_exponent=n,
                                         unit=CONTACT_UNITS[name], **extra)
    return contacts
