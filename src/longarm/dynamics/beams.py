"""The box beams of the long links and the stiffness of the hinge that lumps each one.

Each flexible link is an Euler-Bernoulli beam of length L and bending stiffness ``E I``, clamped
at its joint and loaded at its tip by the rest of the arm. The flexible model replaces it by two
rigid halves joined at mid-span by a torsional spring ``k`` [N m/rad]. A tip load of shear force
``F`` and moment ``M`` gives

* the beam a tip deflection ``F L^3 / (3 E I) + M L^2 / (2 E I)``;
* the hinged link ``(F L / 2 + M) / k * L / 2``.

Equal tip deflections give ``k = c(r) E I / L`` with ``r = M / (F L)`` and
``c(r) = (1/2 + r) / (2/3 + r)`` (:func:`stiffness_factor`): 3/4 for a pure end force (``r = 0``,
the textbook ``3EI/(4L)``), 1 for a pure end moment (``r -> inf``; then the tip slope matches
too).

Which load? The link vibrates carrying **the rest of the arm**, a rigid body of mass ``m_d``,
centre of mass ``e_d`` beyond the tip along the link and inertia ``J_d`` about its centre of mass
(about the bending axis). Its inertia loads the tip as the tip moves: translation ``w`` and
rotation ``w' = 2 w / L`` (the hinged link's shape), so ``F = m_d (w + e_d w') omega^2`` and
``M = e_d F + J_d w' omega^2``, i.e.

    r = e_d / L + J_d / (m_d L (L / 2 + e_d))

(:func:`load_ratio`). The body is taken in the **stretched** configuration (every later link in
line with this one, the tool along link 4: the longest lever, the arm's softest posture). For
the long arm this gives ``c`` of about 0.90 (link 2), 0.90 (link 3) and 0.77 (link 4): links 2 and
3 carry mostly a tip moment, link 4 mostly the wrist's weight as a tip force.
``tests/test_flexible.py`` checks the resulting first frequency of each link against the exact
frequency equation of a continuous cantilever with that tip body (not against this formula).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

__all__ = [
    "E_STEEL",
    "STRETCHED_Q",
    "BeamSection",
    "TipBody",
    "box_second_moments",
    "load_ratio",
    "stiffness_factor",
    "tip_body",
]

#: [Pa] Young's modulus of structural steel (EN 1993-1-1 §3.2.6).
E_STEEL = 210e9
#: [rad] the stretched configuration: link 2 vertical, links 3 and 4 in line with it, the tool
#: along link 4 (``q4 = -pi/2`` undoes link 4's DH offset).
STRETCHED_Q = np.array([0.0, 0.0, 0.0, -np.pi / 2, 0.0, 0.0, 0.0])


@dataclass(frozen=True)
class TipBody:
    """The rest of the arm beyond a link's tip as one rigid body, in the link's frame.

    Attributes:
        mass: ``m_d`` [kg].
        lever: ``e_d``, centre of mass beyond the tip along the link's x axis [m].
        inertia_z, inertia_y: ``J_d`` about its centre of mass, about the link's z (in-plane
            bending) and y (out-of-plane) axes [kg m^2].
    """

    mass: float
    lever: float
    inertia_z: float
    inertia_y: float

    def inertia(self, axis: str) -> float:
        """``J_d`` [kg m^2] about the link's ``"z"`` or ``"y"`` axis."""
        return self.inertia_z if axis == "z" else self.inertia_y


@dataclass(frozen=True)
class BeamSection:
    """The box beam of one flexible link.

    Attributes:
        link: link name (``link2`` ..).
        length: joint-to-joint length L [m] (the DH ``a``).
        width, height: outer section sizes along the link's y and z axes [m].
        wall: wall thickness [m].
        I_z: second moment of area for bending in the plane of motion (about the link z) [m^4].
        I_y: second moment of area for bending out of that plane (about the link y) [m^4].
        beam_mass: the share of the link's mass in its beam primitive [kg].
        tip: the rest of the arm in the stretched configuration (:class:`TipBody`).
    """

    link: str
    length: float
    width: float
    height: float
    wall: float
    I_z: float
    I_y: float
    beam_mass: float
    tip: TipBody

    def second_moment(self, axis: str) -> float:
        """``I`` [m^4] for bending about the link's ``"z"`` (in-plane) or ``"y"`` axis."""
        return self.I_z if axis == "z" else self.I_y

    def load_ratio(self, axis: str) -> float:
        """``r = M / (F L)`` [-] of the tip load for bending about ``axis`` (:func:`load_ratio`)."""
        return load_ratio(self.length, self.tip, axis)

    def stiffness_factor(self, axis: str) -> float:
        """``c(r)`` [-]: the hinge is ``k = c E I / L`` (:func:`stiffness_factor`)."""
        return stiffness_factor(self.load_ratio(axis))

    def hinge_stiffness(self, axis: str, youngs_modulus: float = E_STEEL) -> float:
        """The mid-span spring ``k = c(r) E I / L`` [N m/rad] for bending about ``axis``."""
        return self.stiffness_factor(axis) * youngs_modulus * self.second_moment(axis) / self.length


def box_second_moments(width: float, height: float, wall: float) -> tuple[float, float]:
    """``(I_z, I_y)`` [m^4] of a hollow rectangle, width along y, height along z:
    ``(b h^3 - (b - 2t)(h - 2t)^3) / 12`` about each axis."""
    wi, hi = width - 2.0 * wall, height - 2.0 * wall
    I_z = (height * width**3 - hi * wi**3) / 12.0
    I_y = (width * height**3 - wi * hi**3) / 12.0
    return I_z, I_y


def stiffness_factor(ratio: float) -> float:
    """``c(r) = (1/2 + r) / (2/3 + r)`` [-]: the mid-span hinge ``k = c E I / L`` gives a link the
    tip deflection of an Euler-Bernoulli cantilever under a tip force F and moment ``M = r F L``
    (3/4 for a pure force, 1 for a pure moment)."""
    return (0.5 + ratio) / (2.0 / 3.0 + ratio)


def load_ratio(length: float, tip: TipBody, axis: str) -> float:
    """``r = e_d / L + J_d / (m_d L (L/2 + e_d))`` [-]: moment over force times ``L`` of the
    inertial load the tip body puts on a hinged link of length ``length`` [m] (module docstring);
    0 without a tip body."""
    if tip.mass <= 0.0:
        return 0.0
    return tip.lever / length + tip.inertia(axis) / (tip.mass * length * (length / 2.0 + tip.lever))


def tip_body(model: pin.Model, joint: int, q: np.ndarray = STRETCHED_Q) -> TipBody:
    """The bodies of joints ``joint + 1 ..`` of the rigid ``model`` as one :class:`TipBody` in the
    frame of ``joint`` (whose link ends at joint ``joint + 1``), at configuration ``q`` (7,)
    [rad]."""
    data = model.createData()
    pin.crba(model, data, np.asarray(q, dtype=float))
    pin.forwardKinematics(model, data, np.asarray(q, dtype=float))
    if joint + 1 >= model.njoints:
        return TipBody(0.0, 0.0, 0.0, 0.0)
    Y = data.Ycrb[joint + 1]  # the subtree from joint + 1 on, in joint + 1's frame
    R = data.oMi[joint].rotation.T @ data.oMi[joint + 1].rotation
    inertia = R @ Y.inertia @ R.T
    return TipBody(
        mass=float(Y.mass),
        lever=float((R @ Y.lever)[0]),
        inertia_z=float(inertia[2, 2]),
        inertia_y=float(inertia[1, 1]),
    )
