"""Small systems with known answers for the analysis tests.

- :func:`chain_linear_system`: a 2-DOF fixed-free mass-spring chain with proportional
  damping as a Drake ``LinearSystem`` in absolute coordinates.
- :func:`chain_multibody`: the same chain as a continuous ``MultibodyPlant`` (two
  prismatic joints in series, ``PrismaticSpring`` on each, joint damping), with
  SceneGraph and box geometry so it can be drawn.
- :class:`Duffing`: a TemplateSystem forced Duffing oscillator.

Closed forms for the chain (m1 = m2 = m, k1 = k2 = k, C = beta K):
``w^2 = (k/m)(3 -+ sqrt 5)/2``, ``zeta_i = beta w_i / 2``.
"""

import math

import numpy as np
from pydrake.math import cos
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.multibody.tree import PrismaticJoint, PrismaticSpring, SpatialInertia
from pydrake.systems.framework import DiagramBuilder, LeafSystem_
from pydrake.systems.primitives import LinearSystem
from pydrake.systems.scalar_conversion import TemplateSystem

M, K, BETA = 1.5, 2400.0, 4e-4  # kg, N/m, s (C = BETA K)


def chain_matrices(m=M, k=K, beta=BETA):
    """(M, K, C) of the fixed-free chain in absolute coordinates, SI."""
    Mm = np.diag([m, m])
    Kk = np.array([[2 * k, -k], [-k, k]])
    return Mm, Kk, beta * Kk


def chain_closed_form(m=M, k=K, beta=BETA):
    """Undamped natural frequencies (rad/s) and damping ratios of the chain."""
    w = np.sqrt(k / m * np.array([(3 - math.sqrt(5)) / 2, (3 + math.sqrt(5)) / 2]))
    return w, beta * w / 2


def chain_linear_system(m=M, k=K, beta=BETA):
    """Diagram: input ``shaker_force`` (N, on mass 2); output ``response`` = [x1, x2, a1]
    (m, m, m/s^2); states [x1, x2, v1, v2]."""
    Mm, Kk, Cc = chain_matrices(m, k, beta)
    Minv = np.linalg.inv(Mm)
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-Minv @ Kk, -Minv @ Cc]])
    B = np.vstack([np.zeros((2, 1)), Minv @ np.array([[0.0], [1.0]])])
    C = np.vstack([np.eye(2, 4), A[2:3, :]])
    D = np.vstack([np.zeros((2, 1)), B[2:3, :]])
    builder = DiagramBuilder()
    chain = builder.AddSystem(LinearSystem(A=A, B=B, C=C, D=D))
    chain.set_name("chain")
    builder.ExportInput(chain.get_input_port(), "shaker_force")
    builder.ExportOutput(chain.get_output_port(), "response")
    return builder.Build()


def chain_multibody(m=M, k=K, beta=BETA, *, with_visualizer_meshcat=None):
    """Diagram with a continuous MultibodyPlant "plant": body1 slides on the world,
    body2 slides on body1 (joint coordinates q1 = x1, q2 = x2 - x1). Input
    ``actuation`` (N, joint forces); output ``state`` = [q1, q2, v1, v2]."""
    from pydrake.geometry import Box
    from pydrake.math import RigidTransform

    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    inertia = SpatialInertia.SolidBoxWithMass(m, 0.1, 0.1, 0.1)
    b1 = plant.AddRigidBody("body1", inertia)
    b2 = plant.AddRigidBody("body2", inertia)
    c = beta * k
    j1 = plant.AddJoint(PrismaticJoint("slide1", plant.world_frame(), b1.body_frame(),
                                       [1, 0, 0], damping=c))
    j2 = plant.AddJoint(PrismaticJoint("slide2", b1.body_frame(), b2.body_frame(),
                                       [1, 0, 0], damping=c))
    plant.AddForceElement(PrismaticSpring(j1, 0.0, k))
    plant.AddForceElement(PrismaticSpring(j2, 0.0, k))
    plant.AddJointActuator("push1", j1)
    plant.AddJointActuator("push2", j2)
    for i, body in enumerate((b1, b2)):
        plant.RegisterVisualGeometry(body, RigidTransform([0, 0, 0.2 * i]), Box(0.1, 0.1, 0.1),
                                     f"box{i}", np.array([0.2, 0.4 + 0.3 * i, 0.8, 1.0]))
    plant.Finalize()
    builder.ExportInput(plant.get_actuation_input_port(), "actuation")
    builder.ExportOutput(plant.get_state_output_port(), "state")
    if with_visualizer_meshcat is not None:
        from pydrake.geometry import MeshcatVisualizer

        MeshcatVisualizer.AddToBuilder(builder, scene_graph, with_visualizer_meshcat)
    return builder.Build(), plant


@TemplateSystem.define("Duffing_")
def Duffing_(T):
    """Forced Duffing oscillator ``m x'' + c x' + k x + k3 x^3 = F0 cos(w t) + f0 + f1/2``.

    Input ``force`` (2-vector, N); outputs ``state`` [x, v] (m, m/s) and ``accel``
    (m/s^2). Time-periodic through its own forcing ``F0 cos(w t)``.
    """

    class Impl(LeafSystem_[T]):
        def _construct(self, m, c, k, k3, F0, omega, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self._args = (m, c, k, k3, F0, omega)
            self.DeclareContinuousState(1, 1, 0)
            self.DeclareVectorInputPort("force", 2)
            self.DeclareVectorOutputPort("state", 2, self._state,
                                         prerequisites_of_calc={self.xc_ticket()})
            self.DeclareVectorOutputPort("accel", 1, self._accel)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, *other._args, converter=converter)

        def _xddot(self, context):
            m, c, k, k3, F0, omega = self._args
            x, v = context.get_continuous_state_vector().CopyToVector()
            u = self.get_input_port(0).Eval(context)
            f = F0 * cos(omega * context.get_time()) + u[0] + 0.5 * u[1]
            return (f - c * v - k * x - k3 * x * x * x) / m

        def DoCalcTimeDerivatives(self, context, derivatives):
            v = context.get_continuous_state_vector().GetAtIndex(1)
            derivatives.get_mutable_vector().SetFromVector(
                np.array([v, self._xddot(context)]))

        def _state(self, context, output):
            output.SetFromVector(context.get_continuous_state_vector().CopyToVector())

        def _accel(self, context, output):
            output.SetFromVector(np.array([self._xddot(context)]))

    return Impl


Duffing = Duffing_[None]

__all__ = ["Duffing", "chain_closed_form", "chain_linear_system",
           "chain_matrices", "chain_multibody"]
