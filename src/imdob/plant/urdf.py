"""Serial arms described by a URDF, with rigid-body dynamics from Pinocchio (PyPI ``pin``).

:class:`UrdfArm` implements :class:`~imdob.plant.base.Manipulator` on a Pinocchio model:
``M`` by ``crba`` (its upper triangle, mirrored), ``N`` by ``nonLinearEffects``, ``G`` by
``computeGeneralizedGravity``, ``C`` by ``computeCoriolisMatrix``, forward dynamics by ``aba``
and the derivatives by ``computeRNEADerivatives``: at ``q'' = 0`` its ``d tau/dq``, ``d tau/dq'``
are ``dN/dq``, ``dN/dq'``; on a copy of the model without gravity and at ``q' = 0`` its
``d tau/dq`` is ``d(M a)/dq``.

How the actual arm differs from the nominal URDF (:class:`ArmChanges`) is applied to the URDF
text before Pinocchio reads it, so Pinocchio itself merges every addition into the body it is
fixed to: a :class:`Payload` becomes a link fixed to the named link, a mass scale multiplies a
link's mass and inertia tensor (same centre of mass), and rotor inertias (armature) are added
to the joints. Every link's mass and inertia are checked to be physical first.

Conventions and pitfalls handled here:

* Gravity is a vector in the URDF's base frame (default ``(0, 0, -9.81)``, Pinocchio's); an arm
  drawn in the x-y plane, like the paper's, needs ``(0, -9.81, 0)``.
* Only revolute and prismatic joints (``nq = nv = 1``): a ``continuous`` joint (``nq = 2 nv``)
  is refused, naming it. Joints can be locked at a position (``locked``) with
  ``pin.buildReducedModel``; the fingers of a gripper, for instance.
* Pinocchio's derivative functions return views into its ``data``, which the next call
  overwrites: those arrays are copied before they are returned. ``crba``, ``aba``,
  ``nonLinearEffects``, ``computeGeneralizedGravity`` and ``computeCoriolisMatrix`` return new
  arrays (pin 4.1's bindings return by value), which are not copied again (measured: ``aba``
  27.0k -> 25.1k instructions per call for the Panda). Each thread gets its own ``data``.
* Pinocchio is imported only when an arm is built, so ``import imdob`` and the paper's arm do
  not need it.
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
import threading
import xml.etree.ElementTree as ET
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from imdob.errors import InputError, require_finite, require_nonnegative, require_positive

if TYPE_CHECKING:
    import pinocchio

#: Pinocchio's default: ``-z`` of the URDF's base frame [m/s^2].
DEFAULT_GRAVITY: tuple[float, float, float] = (0.0, 0.0, -9.81)
#: URDF attribute order of an inertia tensor.
INERTIA_KEYS: tuple[str, ...] = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
#: Relative tolerance of the physical checks on inertia tensors (rounding in a URDF's digits).
INERTIA_TOLERANCE = 1e-9
#: Name stem of the links that carry payloads in the edited URDF.
PAYLOAD_LINK = "imdob_payload"
#: Largest URDF file read [bytes], checked before reading (the Panda's is about 20 kB).
MAX_URDF_BYTES = 10 * 2**20
#: Most joints (revolute or prismatic, after locking) of an arm. ``imdob loop`` took 25 s on
#: an 8-joint chain and 121 s on a 16-joint one (2 shared cores, 2026-12-22), growing about
#: as n^2.3: a 60-joint arm would run for hours, so it is refused up front.
MAX_JOINTS = 16
#: Largest condition number of the inertia matrix at the neutral configuration: beyond it
#: ``M^-1`` (in every analysis) is not resolved in double precision.
MAX_INERTIA_CONDITION = 1e12


# ----------------------------------------------------------------------------- inputs
def _vector(key: str, value: object, size: int) -> tuple[float, ...]:
    """``value`` as a tuple of ``size`` finite floats, else :class:`InputError`."""
    is_list = isinstance(value, Sequence | np.ndarray) and not isinstance(value, str)
    items = list(value) if is_list else None
    if items is None or len(items) != size:
        raise InputError.rule(key, f"be a list of {size} numbers", value)
    return tuple(require_finite(f"{key}[{i}]", v) for i, v in enumerate(items))


def inertia_matrix(values: Sequence[float]) -> np.ndarray:
    """The symmetric 3x3 tensor from ``(ixx, ixy, ixz, iyy, iyz, izz)`` (URDF order)."""
    xx, xy, xz, yy, yz, zz = values
    return np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]], dtype=float)


def check_inertia(key: str, inertia: Sequence[float]) -> np.ndarray:
    """Check that an inertia tensor about a centre of mass is physical; return its moments.

    Physical: positive semi-definite (a point mass has zero inertia) and the principal moments
    ``a <= b <= c`` satisfy the triangle inequality ``a + b >= c``, each to
    :data:`INERTIA_TOLERANCE` of the largest.

    Parameters
    ----------
    key : str
        Names the tensor in the error message.
    inertia : sequence of float
        ``(ixx, ixy, ixz, iyy, iyz, izz)`` [kg m^2].

    Returns
    -------
    ndarray
        The principal moments, ascending.

    Examples
    --------
    >>> check_inertia("payload.inertia", (1, 0, 0, 1, 0, 3))
    Traceback (most recent call last):
    ...
    imdob.errors.InputError: payload.inertia must satisfy the triangle inequality (each \
principal moment <= the sum of the other two), got principal moments [1.0, 1.0, 3.0]
    """
    moments = np.linalg.eigvalsh(inertia_matrix(inertia))
    tol = INERTIA_TOLERANCE * max(float(moments[-1]), 0.0)
    shown = [float(m) for m in moments]
    if moments[0] < -tol:
        raise InputError(
            f"{key} must be positive semi-definite (principal moments >= 0), "
            f"got principal moments {shown}"
        )
    if moments[0] + moments[1] < moments[2] - tol:
        raise InputError(
            f"{key} must satisfy the triangle inequality (each principal moment <= the sum of "
            f"the other two), got principal moments {shown}"
        )
    return moments


@dataclass(frozen=True)
class Payload:
    """A rigid body fixed to a link of the arm: a tool, a gripped part.

    Parameters
    ----------
    mass : float
        [kg], ``> 0``.
    link : str
        The URDF link it is fixed to (checked when the arm is built).
    com : sequence of 3 float
        Its centre of mass in the link's frame [m].
    inertia : sequence of 6 float
        ``(ixx, ixy, ixz, iyy, iyz, izz)`` about its centre of mass, in the link's axes
        [kg m^2]; default zero (a point mass). Must be physical (:func:`check_inertia`).
    key : str
        Names the payload in error messages (``"plant.actual.payload"``).

    Examples
    --------
    >>> Payload(1.0, "panda_link8", com=(0, 0, 0.05)).com
    (0.0, 0.0, 0.05)
    """

    mass: float
    link: str
    com: tuple[float, ...] = (0.0, 0.0, 0.0)
    inertia: tuple[float, ...] = (0.0,) * 6
    key: str = field(default="payload", compare=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "mass", require_positive(f"{self.key}.mass", self.mass))
        if not isinstance(self.link, str) or not self.link:
            raise InputError.rule(f"{self.key}.link", "be a link name", self.link)
        object.__setattr__(self, "com", _vector(f"{self.key}.com", self.com, 3))
        inertia = _vector(f"{self.key}.inertia", self.inertia, 6)
        check_inertia(f"{self.key}.inertia", inertia)
        object.__setattr__(self, "inertia", inertia)


@dataclass(frozen=True)
class ArmChanges:
    """How an actual arm differs from its URDF: payloads, link mass scales, rotor inertias.

    Parameters
    ----------
    payloads : sequence of Payload
        Bodies fixed to links.
    mass_scale : mapping of str to float
        ``{link: k}``: the link's mass and inertia tensor times ``k > 0`` (same centre of mass,
        as for a uniformly denser link). Stored as sorted ``(link, k)`` pairs.
    armature : sequence of float, optional
        Rotor inertia reflected to each joint [kg m^2 or kg], ``>= 0``, one per joint (checked
        when the arm is built); added to the diagonal of ``M``.
    key : str
        Names the changes in error messages (``"plant.actual"``).

    Examples
    --------
    >>> ArmChanges(mass_scale={"link2": 1.1}).mass_scale
    (('link2', 1.1),)
    """

    payloads: tuple[Payload, ...] = ()
    mass_scale: tuple[tuple[str, float], ...] | Mapping[str, float] = ()
    armature: tuple[float, ...] | None = None
    key: str = field(default="changes", compare=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "payloads", tuple(self.payloads))
        for p in self.payloads:
            if not isinstance(p, Payload):
                raise InputError.rule(f"{self.key}.payload", "be a Payload", p)
        pairs = self.mass_scale.items() if isinstance(self.mass_scale, Mapping) else self.mass_scale
        scales = {}
        for link, k in pairs:
            scales[str(link)] = require_positive(f"{self.key}.mass_scale.{link}", k)
        object.__setattr__(self, "mass_scale", tuple(sorted(scales.items())))
        if self.armature is not None:
            object.__setattr__(
                self,
                "armature",
                tuple(
                    require_nonnegative(f"{self.key}.armature[{i}]", a)
                    for i, a in enumerate(self.armature)
                ),
            )


# ----------------------------------------------------------------------------- URDF text
def _first_line(text: str) -> str:
    lines = [line.strip() for line in str(text).splitlines() if line.strip()]
    return lines[0] if lines else "no reason given"


def read_urdf_file(path: str | Path, key: str = "plant.urdf") -> str:
    """The text of a URDF file; a missing or unreadable file is one :class:`InputError` line."""
    p = Path(path)
    if not p.is_file():
        raise InputError.rule(key, "be an existing URDF file", str(path))
    try:
        size = p.stat().st_size
        if size > MAX_URDF_BYTES:
            raise InputError.rule(
                key, f"be a URDF file of at most {MAX_URDF_BYTES} bytes (it has {size})", str(path)
            )
        with open(p, "rb") as stream:  # at most the bound, even if the file grows meanwhile
            data = stream.read(MAX_URDF_BYTES + 1)
        if len(data) > MAX_URDF_BYTES:
            raise InputError.rule(
                key, f"be a URDF file of at most {MAX_URDF_BYTES} bytes", str(path)
            )
        return data.decode("utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError.rule(key, f"be a readable UTF-8 file ({exc})", str(path)) from None


def _parse_xml(text: str, key: str, source: str) -> ET.Element:
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise InputError.rule(key, f"be a URDF that parses (XML error: {exc})", source) from None
    if root.tag != "robot":
        raise InputError.rule(key, f"be a URDF (root element <robot>, not <{root.tag}>)", source)
    return root


def _float_attribute(element: ET.Element | None, name: str, key: str, default: float) -> float:
    if element is None or element.get(name) is None:
        return default
    return require_finite(key, element.get(name))


def _check_inertial(link: ET.Element, key: str) -> None:
    """A ``<link>``'s ``<inertial>`` (if any) has a mass >= 0 and a physical inertia tensor."""
    inertial = link.find("inertial")
    if inertial is None:
        return
    name = link.get("name")
    mass = _float_attribute(inertial.find("mass"), "value", f"{key} link {name!r} mass", 0.0)
    require_nonnegative(f"{key} link {name!r} mass", mass)
    tensor = inertial.find("inertia")
    inertia = tuple(
        _float_attribute(tensor, k, f"{key} link {name!r} inertia {k}", 0.0) for k in INERTIA_KEYS
    )
    check_inertia(f"{key} link {name!r} inertia", inertia)


def _scale_link(link: ET.Element, k: float, key: str) -> None:
    inertial = link.find("inertial")
    mass = inertial.find("mass") if inertial is not None else None
    if mass is None or not float(mass.get("value", 0.0)) > 0:
        raise InputError.rule(key, "name a link with a mass > 0 in the URDF", link.get("name"))
    mass.set("value", repr(k * float(mass.get("value", 0.0))))
    tensor = inertial.find("inertia")  # type: ignore[union-attr]
    if tensor is not None:
        for attr in INERTIA_KEYS:
            if tensor.get(attr) is not None:
                tensor.set(attr, repr(k * float(tensor.get(attr, 0.0))))


def _attach_payload(root: ET.Element, payload: Payload, index: int) -> None:
    name = f"{PAYLOAD_LINK}_{index}"
    link = ET.SubElement(root, "link", name=name)
    inertial = ET.SubElement(link, "inertial")
    ET.SubElement(inertial, "origin", xyz=" ".join(repr(c) for c in payload.com), rpy="0 0 0")
    ET.SubElement(inertial, "mass", value=repr(payload.mass))
    ET.SubElement(
        inertial,
        "inertia",
        {k: repr(v) for k, v in zip(INERTIA_KEYS, payload.inertia, strict=True)},
    )
    joint = ET.SubElement(root, "joint", name=f"{name}_joint", type="fixed")
    ET.SubElement(joint, "parent", link=payload.link)
    ET.SubElement(joint, "child", link=name)


def _edit_urdf(root: ET.Element, changes: ArmChanges | None, key: str) -> ET.Element:
    """Check every link's inertial and apply mass scales and payloads to a copy of ``root``."""
    root = ET.fromstring(ET.tostring(root))
    links = {link.get("name"): link for link in root.findall("link")}
    for link in links.values():
        _check_inertial(link, key)
    if changes is None:
        return root
    available = ", ".join(repr(n) for n in links)
    for link_name, k in changes.mass_scale:
        if link_name not in links:
            raise InputError.rule(
                f"{changes.key}.mass_scale", f"name links of the URDF ({available})", link_name
            )
        _scale_link(links[link_name], k, f"{changes.key}.mass_scale")
    for index, payload in enumerate(changes.payloads):
        if payload.link not in links:
            raise InputError.rule(
                f"{payload.key}.link", f"be a link of the URDF ({available})", payload.link
            )
        _attach_payload(root, payload, index)
    return root


def edited_urdf(
    text: str,
    changes: ArmChanges | None = None,
    *,
    key: str = "plant.urdf",
    source: str = "<URDF text>",
) -> ET.Element:
    """The URDF as an element tree, every link's inertial checked and ``changes`` applied.

    What :meth:`UrdfArm.from_xml` gives Pinocchio, for another engine to read the same arm
    (:mod:`imdob.plant.mujoco_arm`); rotor inertias (``changes.armature``) are not in a URDF
    and are left to the caller.

    Parameters
    ----------
    text : str
        The URDF.
    changes : ArmChanges, optional
        Payloads and mass scales.
    key, source : str
        Name the input and the file in error messages.

    Returns
    -------
    xml.etree.ElementTree.Element
        A new tree (the caller may change it).
    """
    return _edit_urdf(_parse_xml(text, key, source), changes, key)


@contextlib.contextmanager
def _stderr_captured() -> Iterator[list[str]]:
    """Send file descriptor 2 to a temporary file; the list gets its text on exit.

    urdfdom (inside Pinocchio) prints its parse errors straight to the C ``stderr``, several
    lines each; captured, they become the reason of one :class:`InputError` line instead.
    """
    captured: list[str] = []
    sys.stderr.flush()
    with tempfile.TemporaryFile(mode="w+b") as sink:
        saved = os.dup(2)
        try:
            os.dup2(sink.fileno(), 2)
            yield captured
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            sink.seek(0)
            captured.append(sink.read().decode("utf-8", "replace"))


def _build_model(root: ET.Element, key: str, source: str) -> pinocchio.Model:
    import pinocchio as pin

    with _stderr_captured() as output:
        try:
            return pin.buildModelFromXML(ET.tostring(root, encoding="unicode"))
        except (ValueError, RuntimeError) as exc:
            failure = exc
    errors = [line for line in output[0].splitlines() if line.strip().startswith("Error:")]
    reason = errors[0].strip()[len("Error:") :].strip() if errors else _first_line(failure)
    raise InputError.rule(key, f"be a URDF Pinocchio can read ({reason})", source) from None


def _reduce(model: pinocchio.Model, locked: Mapping[str, float], key: str) -> pinocchio.Model:
    import pinocchio as pin

    q_ref = pin.neutral(model)
    ids = []
    for name, value in locked.items():
        if not model.existJointName(name):
            names = ", ".join(repr(n) for n in list(model.names)[1:])
            raise InputError.rule(f"{key} locked joint", f"be a joint of the URDF ({names})", name)
        joint_id = model.getJointId(name)
        joint = model.joints[joint_id]
        if joint.nq != 1:
            raise InputError.rule(f"{key} locked joint", "have one coordinate", name)
        q_ref[joint.idx_q] = require_finite(f"{key} locked joint {name!r}", value)
        ids.append(joint_id)
    return pin.buildReducedModel(model, ids, q_ref)


# ----------------------------------------------------------------------------- the arm
class _PerThreadData(threading.local):
    """One Pinocchio ``data`` per thread for the model and for its gravity-free copy."""

    def __init__(self, model: pinocchio.Model, model0: pinocchio.Model) -> None:
        self.data = model.createData()
        self.data0 = model0.createData()


class UrdfArm:
    """A serial arm on a Pinocchio model: the :class:`~imdob.plant.base.Manipulator` protocol.

    Build it with :meth:`from_urdf` (a file) or :meth:`from_xml` (URDF text); the built-in
    robots are in :mod:`imdob.plant.robots`. The arm owns a copy of the model and does not
    change after construction; the Pinocchio ``data`` it computes in is per thread, and every
    array it returns is the caller's own.

    Parameters
    ----------
    model : pinocchio.Model
        Revolute and prismatic joints only (one coordinate each); copied.
    name : str
        For messages and reports.
    key : str
        The input key that named the model, for error messages.

    Raises
    ------
    InputError
        A joint that is not revolute or prismatic (a ``continuous`` one has ``nq = 2 nv``), no
        joint at all, or an inertia matrix that is not positive definite.
    """

    def __init__(self, model: pinocchio.Model, *, name: str = "urdf", key: str = "plant.urdf"):
        import pinocchio as pin

        self._pin = pin
        self._name = str(name)
        self._model = pin.Model(model)
        for j in range(1, self._model.njoints):
            joint = self._model.joints[j]
            if joint.nq != 1 or joint.nv != 1:
                kind = "continuous" if (joint.nq, joint.nv) == (2, 1) else joint.shortname()
                raise InputError.rule(
                    f"{key} joint {self._model.names[j]!r}",
                    f"be revolute or prismatic (one coordinate; it has nq = {joint.nq}, "
                    f"nv = {joint.nv})",
                    kind,
                )
        if self._model.nv == 0:
            raise InputError.rule(key, "have at least one revolute or prismatic joint", name)
        if self._model.nv > MAX_JOINTS:
            raise InputError.rule(
                key,
                f"have at most {MAX_JOINTS} revolute or prismatic joints (the analyses grow "
                "about as n^2.3; make the others fixed joints in the URDF)",
                f"{name} with {self._model.nv}",
            )
        lower, upper = self._model.lowerPositionLimit, self._model.upperPositionLimit
        for j in range(self._model.nv):
            if lower[j] > upper[j]:
                raise InputError.rule(
                    f"{key} joint {self._model.names[j + 1]!r} limit",
                    "have lower <= upper",
                    f"lower = {lower[j]:g} > upper = {upper[j]:g}",
                )
        self._model0 = pin.Model(self._model)
        self._model0.gravity = pin.Motion.Zero()
        self._local = _PerThreadData(self._model, self._model0)
        self._zero = np.zeros(self._model.nv)
        self._check_positive_definite(key)

    def _check_positive_definite(self, key: str) -> None:
        q = self._pin.neutral(self._model)
        M = self.inertia(q)
        try:
            if not np.all(np.isfinite(M)):
                raise np.linalg.LinAlgError("non-finite")
            np.linalg.cholesky(M)
        except np.linalg.LinAlgError:
            weakest = self.joint_names[int(np.argmin(np.diag(M)))]
            raise InputError.rule(
                key,
                "give a positive definite inertia matrix at the neutral configuration "
                f"(joint {weakest!r} has the smallest diagonal entry)",
                np.diag(M).tolist(),
            ) from None
        eigenvalues = np.linalg.eigvalsh(M)
        if not eigenvalues[0] * MAX_INERTIA_CONDITION >= eigenvalues[-1]:
            weakest = self.joint_names[int(np.argmin(np.diag(M)))]
            raise InputError.rule(
                key,
                f"give an inertia matrix at the neutral configuration with condition number "
                f"<= {MAX_INERTIA_CONDITION:g} (eigenvalues {eigenvalues[0]:.3g} to "
                f"{eigenvalues[-1]:.3g}; joint {weakest!r} has the smallest diagonal entry: "
                "a link mass or inertia too small for double precision)",
                self._name,
            )

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_xml(
        cls,
        text: str,
        *,
        gravity: Sequence[float] = DEFAULT_GRAVITY,
        changes: ArmChanges | None = None,
        locked: Mapping[str, float] | None = None,
        name: str | None = None,
        key: str = "plant.urdf",
        source: str = "<URDF text>",
    ) -> UrdfArm:
        """An arm from URDF text.

        Parameters
        ----------
        text : str
            The URDF.
        gravity : sequence of 3 float
            Gravitational acceleration in the URDF's base frame [m/s^2].
        changes : ArmChanges, optional
            Payloads, mass scales and rotor inertias of this arm relative to the URDF.
        locked : mapping of str to float, optional
            ``{joint: position}`` for joints held fixed (removed from ``q``).
        name : str, optional
            Default: the URDF's robot name.
        key : str
            The input key the URDF came from, for error messages.
        source : str
            The URDF's file name (or a description), for error messages.

        Returns
        -------
        UrdfArm

        Raises
        ------
        InputError
            Text that does not parse, an unphysical mass or inertia, a change naming a link that
            does not exist, a joint that is not revolute or prismatic, gravity or armature of
            the wrong length.
        """
        import pinocchio as pin

        g = _vector("plant.gravity", gravity, 3)
        root = edited_urdf(text, changes, key=key, source=source)
        model = _build_model(root, key, source)
        if locked:
            model = _reduce(model, locked, key)
        model.gravity = pin.Motion(np.array([*g, 0.0, 0.0, 0.0]))
        if changes is not None and changes.armature is not None:
            if len(changes.armature) != model.nv:
                raise InputError.rule(
                    f"{changes.key}.armature",
                    f"have one entry per joint ({model.nv})",
                    list(changes.armature),
                )
            model.armature = model.armature + np.array(changes.armature)
        return cls(model, name=root.get("name", "urdf") if name is None else name, key=key)

    @classmethod
    def from_urdf(cls, path: str | Path, **options: Any) -> UrdfArm:
        """An arm from a URDF file; ``options`` as for :meth:`from_xml` (``key`` names the file).

        Examples
        --------
        >>> UrdfArm.from_urdf("no/such/arm.urdf", key="plant.nominal.urdf")
        Traceback (most recent call last):
        ...
        imdob.errors.InputError: plant.nominal.urdf must be an existing URDF file, \
got 'no/such/arm.urdf'
        """
        key = options.get("key", "plant.urdf")
        return cls.from_xml(read_urdf_file(path, key), source=str(path), **options)

    # ------------------------------------------------------------------ description
    def __repr__(self) -> str:
        return f"UrdfArm({self._name!r}, n={self.n})"

    def __getstate__(self) -> dict[str, Any]:
        return {"model": self._model, "name": self._name}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(state["model"], name=state["name"])  # type: ignore[misc]

    @property
    def name(self) -> str:
        """The arm's name (the URDF's robot name unless given)."""
        return self._name

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self._model.nv)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The URDF's joint names, in ``q`` order."""
        return tuple(self._model.names[1:])

    @property
    def effort(self) -> np.ndarray:
        """The URDF's ``effort`` limit per joint [N m for revolute, N for prismatic joints]."""
        return np.array(self._model.effortLimit, dtype=float)

    @property
    def position_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """The URDF's ``(lower, upper)`` per joint [rad or m]."""
        return (
            np.array(self._model.lowerPositionLimit, dtype=float),
            np.array(self._model.upperPositionLimit, dtype=float),
        )

    @property
    def gravity_vector(self) -> tuple[float, float, float]:
        """Gravitational acceleration in the base frame [m/s^2]."""
        g = self._model.gravity.linear
        return (float(g[0]), float(g[1]), float(g[2]))

    @property
    def armature(self) -> np.ndarray:
        """Rotor inertia per joint, on the diagonal of ``M``."""
        return np.array(self._model.armature, dtype=float)

    @property
    def damping(self) -> np.ndarray:
        """Viscous friction per joint, the URDF's ``<dynamics damping>`` [N m s/rad].

        Pinocchio reads it (``model.damping``) but its dynamics ignore it, as do this arm's;
        :class:`~imdob.plant.friction.JointFriction` applies it.
        """
        return np.array(self._model.damping, dtype=float)

    @property
    def friction(self) -> np.ndarray:
        """Coulomb friction per joint, the URDF's ``<dynamics friction>`` [N m] (see
        :attr:`damping`)."""
        return np.array(self._model.friction, dtype=float)

    @property
    def total_mass(self) -> float:
        """Mass of all moving bodies [kg] (payloads included)."""
        return float(sum(self._model.inertias[j].mass for j in range(1, self._model.njoints)))

    def pinocchio_model(self) -> pinocchio.Model:
        """A copy of the Pinocchio model (changing it does not change the arm)."""
        return self._pin.Model(self._model)

    # ------------------------------------------------------------------ dynamics
    def inertia(self, q: np.ndarray) -> np.ndarray:
        """``M(q)`` by ``crba`` (armature included).

        Pinocchio's binding mirrors the upper triangle ``crba`` computes and returns a new
        array, so neither is done again here (measured: 20.7k -> 12.9k instructions per call
        for the Panda).
        """
        return self._pin.crba(self._model, self._local.data, np.asarray(q, dtype=float))

    def coriolis(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """``C(q, q')`` by ``computeCoriolisMatrix`` (``M' - 2 C`` skew-symmetric)."""
        q, dq = np.asarray(q, dtype=float), np.asarray(dq, dtype=float)
        return self._pin.computeCoriolisMatrix(self._model, self._local.data, q, dq)

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """``G(q)`` by ``computeGeneralizedGravity``."""
        q = np.asarray(q, dtype=float)
        return self._pin.computeGeneralizedGravity(self._model, self._local.data, q)

    def bias(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """``N(q, q') = C q' + G`` by ``nonLinearEffects``."""
        q, dq = np.asarray(q, dtype=float), np.asarray(dq, dtype=float)
        return self._pin.nonLinearEffects(self._model, self._local.data, q, dq)

    def acceleration(self, q: np.ndarray, dq: np.ndarray, torque: np.ndarray) -> np.ndarray:
        """Forward dynamics ``q'' = M^-1 (torque - N)`` by ``aba`` (armature included)."""
        q, dq = np.asarray(q, dtype=float), np.asarray(dq, dtype=float)
        tau = np.asarray(torque, dtype=float)
        return self._pin.aba(self._model, self._local.data, q, dq, tau)

    def inertia_jacobian(self, q: np.ndarray, a: np.ndarray) -> np.ndarray:
        """``d(M(q) a)/dq``: ``d tau/dq`` of RNEA at ``q' = 0``, ``q'' = a`` without gravity."""
        q, a = np.asarray(q, dtype=float), np.asarray(a, dtype=float)
        data0 = self._local.data0
        return self._pin.computeRNEADerivatives(self._model0, data0, q, self._zero, a)[0].copy()

    def bias_jacobian(self, q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(dN/dq, dN/dq')``: ``(d tau/dq, d tau/dq')`` of RNEA at ``q'' = 0``."""
        q, dq = np.asarray(q, dtype=float), np.asarray(dq, dtype=float)
        d_dq, d_ddq, _ = self._pin.computeRNEADerivatives(
            self._model, self._local.data, q, dq, self._zero
        )
        return d_dq.copy(), d_ddq.copy()

    def acceleration_jacobian(
        self, q: np.ndarray, dq: np.ndarray, torque: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(d q''/dq, d q''/dq', M^-1)`` of :meth:`acceleration` by ``computeABADerivatives``.

        Not part of the :class:`~imdob.plant.base.Manipulator` protocol: the closed loop's
        Jacobian uses it when the plant has it (one call where the protocol takes two
        derivative calls, ``crba`` and a solve).
        """
        q, dq = np.asarray(q, dtype=float), np.asarray(dq, dtype=float)
        tau = np.asarray(torque, dtype=float)
        d_dq, d_ddq, M_inv = self._pin.computeABADerivatives(
            self._model, self._local.data, q, dq, tau
        )
        return d_dq.copy(), d_ddq.copy(), M_inv.copy()

    def potential_energy(self, q: np.ndarray) -> float:
        """``P(q)`` with ``G = dP/dq`` (zero at the base frame's origin)."""
        q = np.asarray(q, dtype=float)
        return float(self._pin.computePotentialEnergy(self._model, self._local.data, q))

    def energy(self, q: np.ndarray, dq: np.ndarray) -> float:
        """Total energy ``q'^T M q' / 2 + P(q)``."""
        dq = np.asarray(dq, dtype=float)
        return 0.5 * float(dq @ self.inertia(q) @ dq) + self.potential_energy(q)
