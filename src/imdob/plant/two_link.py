"""Manipulator dynamics ``M(q) q'' + C(q, q') q' + G(q) = tau + tau_d`` (paper, eq. 1).

:class:`TwoLinkArm` is the 2-DOF planar arm of Section V (angles from the horizontal, so
gravity enters through ``cos``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from imdob.errors import InputError, require_positive

#: Readings of ``d1`` (docs/theory.md, section 11); see :class:`TwoLinkArm`.
INERTIA_MODELS = ("consistent", "literal")


@dataclass(frozen=True)
class LinkParameters:
    """Masses [kg], lengths [m], centre-of-mass distances [m] and inertias [kg m^2] of a 2-link arm.

    ``I1``, ``I2`` are the inertias about the centres of mass (``Ic1``, ``Ic2`` in docs/theory.md,
    section 2).
    """

    m1: float
    m2: float
    l1: float
    l2: float
    I1: float
    I2: float
    lc1: float
    lc2: float

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            require_positive(f.name, getattr(self, f.name))

    def to_dict(self) -> dict[str, float]:
        """Plain dictionary of the parameters."""
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class TwoLinkArm:
    """The 2-link planar arm of Section V.

    Parameters
    ----------
    links : LinkParameters
        Masses, lengths, centre-of-mass distances and inertias.
    g : float
        Gravitational acceleration [m/s^2].
    inertia_model : {"consistent", "literal"}
        Reading of ``d1`` (docs/theory.md, section 11): ``"consistent"`` is
        ``m1 lc1^2 + m2 l1^2 + Ic1``; ``"literal"`` is ``m1 lc1^2 + m2 (l1^2 + lc2^2 + 2 l1 lc2)
        + Ic1``, as the extracted text can be read (it double-counts link 2).

    Examples
    --------
    >>> from imdob.scenario.model import load_scenario
    >>> arm = load_scenario().arm("nominal")
    >>> arm.inertia(np.zeros(2)).round(4)
    array([[3.8906, 1.2188],
           [1.2188, 0.6562]])
    """

    links: LinkParameters
    g: float = 9.81
    inertia_model: Literal["consistent", "literal"] = "consistent"

    def __post_init__(self) -> None:
        if self.inertia_model not in INERTIA_MODELS:
            raise InputError.rule(
                "inertia_model", f"be one of {INERTIA_MODELS}", self.inertia_model
            )

    @property
    def n(self) -> int:
        """Number of joints (2)."""
        return 2

    @property
    def joint_names(self) -> tuple[str, ...]:
        """``("joint1", "joint2")``."""
        return ("joint1", "joint2")

    @property
    def effort(self) -> None:
        """``None``: the paper states no torque limits."""
        return None

    @property
    def position_limits(self) -> None:
        """``None``: the paper states no joint limits."""
        return None

    # Constant parts of M: d1, d3, and the coefficient h of cos q2 / sin q2.
    @property
    def d1(self) -> float:
        """``d1`` of ``M`` (see ``inertia_model``)."""
        p = self.links
        if self.inertia_model == "consistent":
            return p.m1 * p.lc1**2 + p.m2 * p.l1**2 + p.I1
        return p.m1 * p.lc1**2 + p.m2 * (p.l1**2 + p.lc2**2 + 2 * p.l1 * p.lc2) + p.I1

    @property
    def d3(self) -> float:
        """``d3 = m2 lc2^2 + Ic2``."""
        return self.links.m2 * self.links.lc2**2 + self.links.I2

    @property
    def h(self) -> float:
        """``m2 l1 lc2``: ``d2 = h cos q2``, ``c1 = h q2' sin q2``, ``c2 = h q1' sin q2``."""
        return self.links.m2 * self.links.l1 * self.links.lc2

    def inertia(self, q: np.ndarray) -> np.ndarray:
        """``M(q) = [[d1 + 2 d2 + d3, d2 + d3], [d2 + d3, d3]]``, ``d2 = h cos q2``."""
        d2 = self.h * math.cos(q[1])
        d3 = self.d3
        return np.array([[self.d1 + 2 * d2 + d3, d2 + d3], [d2 + d3, d3]])

    def inertia_q2(self, q2: np.ndarray) -> np.ndarray:
        """``M`` for many ``q2`` (``M`` does not depend on ``q1``), ``(..., 2, 2)``."""
        d2 = self.h * np.cos(np.asarray(q2, dtype=float))
        d3 = self.d3
        out = np.empty((*d2.shape, 2, 2))
        out[..., 0, 0] = self.d1 + 2 * d2 + d3
        out[..., 0, 1] = out[..., 1, 0] = d2 + d3
        out[..., 1, 1] = d3
        return out

    def coriolis(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """``C = [[-c1, -c1 - c2], [c2, 0]]``, ``c1 = h q2' sin q2``, ``c2 = h q1' sin q2``."""
        hs = self.h * math.sin(q[1])
        c1, c2 = hs * dq[1], hs * dq[0]
        return np.array([[-c1, -c1 - c2], [c2, 0.0]])

    @property
    def k1(self) -> float:
        """``(m1 lc1 + m2 l1) g``: ``g1 = k1 cos q1``."""
        p = self.links
        return (p.m1 * p.lc1 + p.m2 * p.l1) * self.g

    @property
    def k2(self) -> float:
        """``m2 lc2 g``: ``g2 = k2 cos(q1 + q2)``."""
        return self.links.m2 * self.links.lc2 * self.g

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """``G = [g1 + g2, g2]``.

        ``g1 = (m1 lc1 + m2 l1) g cos q1``, ``g2 = m2 lc2 g cos(q1 + q2)``.
        """
        g1 = self.k1 * math.cos(q[0])
        g2 = self.k2 * math.cos(q[0] + q[1])
        return np.array([g1 + g2, g2])

    def bias(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """``N(q, q') = C(q, q') q' + G(q)``."""
        return self.coriolis(q, dq) @ np.asarray(dq, dtype=float) + self.gravity(q)

    def potential_energy(self, q: np.ndarray) -> float:
        """``P(q)`` with ``G = dP/dq``: ``(m1 lc1 + m2 l1) g sin q1 + m2 lc2 g sin(q1 + q2)``."""
        return self.k1 * math.sin(q[0]) + self.k2 * math.sin(q[0] + q[1])

    def energy(self, q: np.ndarray, dq: np.ndarray) -> float:
        """Total energy ``q'^T M q' / 2 + P(q)``."""
        dq = np.asarray(dq, dtype=float)
        return 0.5 * float(dq @ self.inertia(q) @ dq) + self.potential_energy(q)

    def acceleration(self, q: np.ndarray, dq: np.ndarray, torque: np.ndarray) -> np.ndarray:
        """Forward dynamics ``q'' = M(q)^-1 (torque - N(q, q'))`` (torque includes ``tau_d``)."""
        return np.linalg.solve(self.inertia(q), np.asarray(torque, dtype=float) - self.bias(q, dq))

    # ------------------------------------------------------------- analytic derivatives
    def inertia_derivative(self, q: np.ndarray) -> np.ndarray:
        """``dM/dq2 = -h sin q2 [[2, 1], [1, 0]]`` (``M`` does not depend on ``q1``).

        With it ``M' = (dM/dq2) q2'``, and :meth:`coriolis` satisfies ``M' - 2 C`` skew-symmetric.
        """
        d = -self.h * math.sin(q[1])
        return np.array([[2 * d, d], [d, 0.0]])

    def inertia_jacobian(self, q: np.ndarray, a: np.ndarray) -> np.ndarray:
        """``d(M(q) a)/dq``: column 1 is ``(dM/dq2) a``; column 0 is zero (no ``q1`` in ``M``)."""
        out = np.zeros((2, 2))
        out[:, 1] = self.inertia_derivative(q) @ np.asarray(a, dtype=float)
        return out

    def bias_jacobian(self, q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(dN/dq, dN/dq')`` of ``N = C(q, q') q' + G(q)``, each ``(2, 2)``.

        ``N1 = -h sin q2 (2 q1' q2' + q2'^2) + k1 cos q1 + k2 cos(q1 + q2)`` and
        ``N2 = h sin q2 q1'^2 + k2 cos(q1 + q2)``.

        Examples
        --------
        >>> from imdob.scenario.model import load_scenario
        >>> arm = load_scenario().arm("actual")
        >>> dn_dq, dn_ddq = arm.bias_jacobian(np.array([0.1, 0.2]), np.zeros(2))
        >>> bool(np.all(dn_ddq == 0))  # no velocity, no Coriolis sensitivity
        True
        """
        w1, w2 = float(dq[0]), float(dq[1])
        s2, c2 = math.sin(q[1]), math.cos(q[1])
        hs, hc = self.h * s2, self.h * c2
        g12 = -self.k2 * math.sin(q[0] + q[1])
        g1 = -self.k1 * math.sin(q[0])
        dn_dq = np.array(
            [[g1 + g12, -hc * (2 * w1 * w2 + w2 * w2) + g12], [g12, hc * w1 * w1 + g12]]
        )
        dn_ddq = np.array([[-2 * hs * w2, -2 * hs * (w1 + w2)], [2 * hs * w1, 0.0]])
        return dn_dq, dn_ddq


#: Joint limits written into :func:`two_link_urdf` [rad] (a URDF's revolute joint needs some;
#: the paper's arm has none, so they are far outside any motion).
TWO_LINK_URDF_LIMIT = 1000.0


def two_link_gravity(g: float) -> tuple[float, float, float]:
    """The gravity vector of :func:`two_link_urdf`'s base frame: ``(0, -g, 0)`` [m/s^2].

    The paper's arm is drawn in the x-y plane with angles from the horizontal x-axis, so its
    gravity ``G = dP/dq`` with ``P = m g y`` points along ``-y``. (A URDF has no gravity; the
    engine that reads it is given this vector.)
    """
    return (0.0, -float(g), 0.0)


def two_link_urdf(links: LinkParameters) -> str:
    """URDF text of the paper's 2-link planar arm, for engines that read URDF (Pinocchio, MuJoCo).

    Two revolute joints about ``z`` (``joint1`` at the base, ``joint2`` at ``(l1, 0, 0)`` of
    link 1), each link's centre of mass at ``(lc, 0, 0)`` of its frame, so ``q = 0`` is the arm
    stretched along ``x``. The inertia about the centre of mass is ``diag(I, I, I)``: only
    ``izz = I`` enters the planar dynamics; equal moments are physical (triangle inequality)
    for every engine. With gravity :func:`two_link_gravity` it has the ``M`` and ``N`` of
    :class:`TwoLinkArm` with ``inertia_model = "consistent"`` (the ``"literal"`` reading is no
    rigid body).

    Parameters
    ----------
    links : LinkParameters
        Masses, lengths, centre-of-mass distances and inertias.

    Returns
    -------
    str
        The URDF (robot ``two_link``, links ``base``, ``link1``, ``link2``).

    Examples
    --------
    >>> text = two_link_urdf(LinkParameters(1, 1, 1, 1, 0.1, 0.1, 0.5, 0.5))
    >>> text.count("<joint "), 'axis xyz="0 0 1"' in text
    (2, True)
    """
    p = links
    limit = f'<limit effort="0" velocity="0" lower="{-TWO_LINK_URDF_LIMIT!r}" ' + (
        f'upper="{TWO_LINK_URDF_LIMIT!r}"/>'
    )
    parts = ['<robot name="two_link">', '<link name="base"/>']
    for i, (m, lc, inertia, parent, x) in enumerate(
        ((p.m1, p.lc1, p.I1, "base", 0.0), (p.m2, p.lc2, p.I2, "link1", p.l1)), start=1
    ):
        moments = f'ixx="{inertia!r}" iyy="{inertia!r}" izz="{inertia!r}" ixy="0" ixz="0" iyz="0"'
        parts += [
            f'<link name="link{i}"><inertial><origin xyz="{lc!r} 0 0"/>'
            f'<mass value="{m!r}"/><inertia {moments}/></inertial></link>',
            f'<joint name="joint{i}" type="revolute"><parent link="{parent}"/>'
            f'<child link="link{i}"/><origin xyz="{x!r} 0 0"/><axis xyz="0 0 1"/>{limit}</joint>',
        ]
    return "\n".join([*parts, "</robot>"]) + "\n"
