"""The free-free modal basis of the lumped vehicle structure (docs/conventions.md §2).

``modal_basis(structure)`` returns the two rigid-body modes (computed directly) and the elastic
modes (by the transfer matrix method of :mod:`launchdiv_ros.core.tmm`, or by the lumped finite
element check of :mod:`launchdiv_ros.core.fe_beam`), ascending in frequency.

Normalisation: unit generalised mass, Σ_j (m_j y_jk² + J_j ψ_jk²) = 1, so ΦᵀMΦ = I with the
lumped mass matrix M = diag(m_1, J_1, …) and ΦᵀKΦ = diag(ω_k²). The paper's Eq. 6d divides by
(Σ_j m_j y_jk²)^½ only, dropping the rotary-inertia term: with J_j > 0 its modes are not
orthonormal (ΦᵀMΦ ≠ I) and the modal equations would couple; with every J_j = 0 the two agree.
Units: y_jk in kg^-½ and ψ_jk in rad·m⁻¹·kg^-½, so a modal coordinate q_k is in kg^½·m.

Sign convention (deterministic, the same for both methods): the nose deflection y_1k > 0; if it
vanishes to round-off (|y_1k| ≤ 1e-9 max_j |y_jk|), the first station with |y_jk| ≥ 1e-3 max|y|
is made positive. The rigid modes: translation y = +c, ψ = 0; pitch y_j = −(x_j − x_cg)·c,
ψ_j = −c (nose-up rotation, docs/conventions.md §1), c > 0 normalising.

Moment M (N·m, EI y'' = M) and shear V (N, M' = V) are those just aft of each station (at the
fore end of span j); zero at the last station (free end) and for the rigid modes.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Literal, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from launchdiv_ros.core import fe_beam, tmm
from launchdiv_ros.core.errors import InputError
from launchdiv_ros.core.loads import frozen_array
from launchdiv_ros.core.tmm import StructureLike

FloatArray = NDArray[np.float64]

NORMALISATION = ("unit generalised mass: sum_j (m_j*y_jk^2 + J_j*psi_jk^2) = 1 "
                 "(paper Eq. 6d keeps only the m_j term); y in kg^-1/2, psi in rad/(m*kg^1/2); "
                 "sign: nose deflection y_1k > 0")

#: Relative tolerance of the TMM/FE frequency agreement that ``check_against_fe`` accepts, on
#: top of eigh's own absolute error ~ eps·ω²_max (which dominates the lowest modes of long models).
CHECK_FREQUENCY_RTOL = 1e-8
CHECK_SHAPE_RTOL = 1e-6


class ModalBasisLike(Protocol):
    """What the response needs of a modal basis: :class:`ModalBasis`, or one read back from the
    graph's messages (interfaces.arrays.DecodedBasis). Units as in ModalBasis."""

    @property
    def stations_x(self) -> FloatArray: ...  # x_j, m (N,)

    @property
    def frequencies(self) -> FloatArray: ...  # ω_k, rad/s (K,), the two rigid modes first

    @property
    def deflection(self) -> FloatArray: ...  # y_jk (K, N), unit generalised mass

    @property
    def slope(self) -> FloatArray: ...  # ψ_jk (K, N)


class ModeShapesLike(Protocol):
    """The shapes alone (what the deformed-shape aerodynamics need): a :class:`ModalBasis`, a
    basis read back from messages, or the shapes of the modes message. Units as in ModalBasis."""

    @property
    def stations_x(self) -> FloatArray: ...  # x_j, m (N,)

    @property
    def deflection(self) -> FloatArray: ...  # y_jk (K, N)

    @property
    def slope(self) -> FloatArray: ...  # ψ_jk (K, N)


@dataclass(frozen=True, eq=False)
class ModeShapes:
    """Mode shapes at the stations without their frequencies: x_j (N,) m, y_jk and ψ_jk (K, N)
    per unit modal coordinate (ModalBasis units)."""

    stations_x: FloatArray
    deflection: FloatArray
    slope: FloatArray


@dataclass(frozen=True, eq=False)
class ModalBasis:
    """Modes of the free-free lumped beam, ascending in ω, the two rigid modes first.

    Attributes:
        stations_x: x_j, m from the nose tip (N,).
        frequencies: ω_k, rad/s (K,); exactly 0.0 for the two rigid modes.
        deflection: y_jk (K, N), kg^-½ (unit generalised mass, see the module docstring).
        slope: ψ_jk = ∂y/∂x (K, N), rad·m⁻¹·kg^-½.
        moment: bending moment just aft of station j (K, N), N·m per unit modal coordinate.
        shear: shear force just aft of station j (K, N), N per unit modal coordinate.
        normalisation: how the shapes are scaled and signed (text).
        method: ``"tmm"`` or ``"fe"``, the solver of the elastic modes.
    """

    stations_x: FloatArray
    frequencies: FloatArray
    deflection: FloatArray
    slope: FloatArray
    moment: FloatArray
    shear: FloatArray
    normalisation: str = NORMALISATION
    method: str = "tmm"

    def __post_init__(self) -> None:
        x = frozen_array(self.stations_x)
        w = frozen_array(self.frequencies)
        object.__setattr__(self, "stations_x", x)
        object.__setattr__(self, "frequencies", w)
        for name in ("deflection", "slope", "moment", "shear"):
            values = frozen_array(getattr(self, name))
            if values.shape != (w.size, x.size):
                raise ValueError(f"{name} has shape {values.shape}, expected {(w.size, x.size)}")
            object.__setattr__(self, name, values)

    @property
    def count(self) -> int:
        """Number of modes K, the two rigid ones included."""
        return int(self.frequencies.size)

    @property
    def elastic_count(self) -> int:
        return self.count - 2

    @property
    def station_count(self) -> int:
        return int(self.stations_x.size)

    @property
    def frequencies_hz(self) -> FloatArray:
        """f_k = ω_k / 2π, Hz."""
        return self.frequencies / (2.0 * np.pi)

    def truncated(self, count: int) -> ModalBasis:
        """The lowest ``count`` modes (2 ≤ count ≤ self.count; InputError otherwise)."""
        count = _check_count(count, self.count, "count")
        return replace(self, frequencies=self.frequencies[:count],
                       deflection=self.deflection[:count], slope=self.slope[:count],
                       moment=self.moment[:count], shear=self.shear[:count])

    def generalised_mass(self, structure: StructureLike) -> FloatArray:
        """ΦᵀMΦ (K × K) with the lumped mass matrix: the identity for this basis."""
        mass = np.asarray(structure.mass, dtype=float)
        inertia = np.asarray(structure.rotary_inertia, dtype=float)
        return (self.deflection * mass) @ self.deflection.T + (self.slope * inertia) @ self.slope.T

    def to_json(self) -> dict[str, object]:
        """The JSON document of ``launchdiv modes --json`` (SI units, keys fixed)."""
        return {
            "stations_x_m": self.stations_x.tolist(),
            "frequencies_rad_s": self.frequencies.tolist(),
            "modes": [
                {"frequency_rad_s": float(self.frequencies[k]),
                 "deflection": self.deflection[k].tolist(),
                 "slope": self.slope[k].tolist()}
                for k in range(self.count)
            ],
            "normalisation": self.normalisation,
        }


def _check_count(count: object, maximum: int, field: str) -> int:
    if isinstance(count, bool) or not isinstance(count, int | np.integer):
        raise InputError(f"{field} = {count!r}: must be an integer number of modes")
    if not 2 <= int(count) <= maximum:
        raise InputError(f"{field} = {count}: must be between 2 (the rigid modes) and the "
                         f"{maximum} degrees of freedom of the structure")
    return int(count)


def rigid_modes(structure: StructureLike) -> tuple[FloatArray, FloatArray]:
    """The two rigid-body modes (deflection, slope), each (2, N), mass-normalised.

    Translation y = c₁, ψ = 0; pitch about the centre of mass y_j = −(x_j − x_cg)·c₂, ψ = −c₂
    (a nose-up rotation θ = c₂, ψ = −θ), with c₁ = (Σm)^-½ and c₂ = (Σ m (x − x_cg)² + Σ J)^-½.
    """
    x = np.asarray(structure.x, dtype=float)
    mass = np.asarray(structure.mass, dtype=float)
    inertia = np.asarray(structure.rotary_inertia, dtype=float)
    x_cg = float(np.dot(mass, x) / np.sum(mass))
    arm = x - x_cg
    translation = 1.0 / np.sqrt(np.sum(mass))
    pitch = 1.0 / np.sqrt(np.dot(mass, arm * arm) + np.sum(inertia))
    deflection = np.stack([np.full(x.size, translation), -arm * pitch])
    slope = np.stack([np.zeros(x.size), np.full(x.size, -pitch)])
    return deflection, slope


def _normalise(deflection: FloatArray, slope: FloatArray, moment: FloatArray, shear: FloatArray,
               mass: FloatArray, inertia: FloatArray) -> tuple[FloatArray, ...]:
    """Scale to unit generalised mass and apply the sign convention (row-wise)."""
    generalised = np.sum(mass * deflection**2, axis=1) + np.sum(inertia * slope**2, axis=1)
    scale = 1.0 / np.sqrt(generalised)
    peak = np.max(np.abs(deflection), axis=1)
    nose = deflection[:, 0]
    first_large = np.argmax(np.abs(deflection) >= 1e-3 * peak[:, None], axis=1)
    reference = np.where(np.abs(nose) > 1e-9 * peak, nose,
                         deflection[np.arange(deflection.shape[0]), first_large])
    scale = np.where(reference < 0.0, -scale, scale)[:, None]
    return deflection * scale, slope * scale, moment * scale, shear * scale


def modal_basis(structure: StructureLike, count: int | None = None,
                method: Literal["tmm", "fe"] = "tmm") -> ModalBasis:
    """The ``count`` lowest free-free modes (rigid ones included), ascending in ω (rad/s).

    ``count`` None means every mode: the degrees of freedom, 2N with all J_j > 0 (N + the number
    of stations with J_j > 0 in general). ``method`` "tmm" (the transfer matrix method, every
    root accounted for by the eigenvalue count) or "fe" (cubic-Hermite lumped FE with
    ``scipy.linalg.eigh``, the independent check). Raises InputError for a count outside
    [2, degrees of freedom] or an unknown method; :class:`tmm.RootCountError` if the TMM could
    not account for every root (never silently fewer modes).
    """
    dof = tmm.degrees_of_freedom(structure)
    count = dof if count is None else _check_count(count, dof, "count")
    if method not in ("tmm", "fe"):
        raise InputError(f"method = {method!r}: must be 'tmm' or 'fe'")
    mass = np.asarray(structure.mass, dtype=float)
    inertia = np.asarray(structure.rotary_inertia, dtype=float)
    n = mass.size
    rigid_y, rigid_psi = rigid_modes(structure)
    elastic = count - 2
    if method == "tmm":
        modes = tmm.elastic_modes(structure, elastic)
        omega = modes.omega
        y, psi = modes.states.deflection, modes.states.slope
        moment, shear = modes.states.moment, modes.states.shear
    else:
        solved = fe_beam.fe_modes(structure)
        shapes = solved.shapes[2:count]
        omega = np.sqrt(np.maximum(solved.omega_squared[2:count], 0.0))
        y, psi = shapes[:, 0::2], shapes[:, 1::2]
        moment, shear = fe_beam.span_end_forces(structure, shapes)
    y, psi, moment, shear = _normalise(y, psi, moment, shear, mass, inertia)
    zeros = np.zeros((2, n))
    return ModalBasis(
        stations_x=np.asarray(structure.x, dtype=float),
        frequencies=np.concatenate([[0.0, 0.0], omega]),
        deflection=np.concatenate([rigid_y, y]),
        slope=np.concatenate([rigid_psi, psi]),
        moment=np.concatenate([zeros, moment]),
        shear=np.concatenate([zeros, shear]),
        normalisation=NORMALISATION,
        method=method,
    )


@dataclass(frozen=True)
class BasisComparison:
    """Largest differences between two bases of the same structure (elastic modes).

    ``frequency`` max_k |ω_a/ω_b − 1|; ``shape`` max_k max_j |φ_a − φ_b| / max_j |φ_a| over
    y and ψ·L_ref after sign alignment; ``frequency_ok`` / ``shape_ok`` against the tolerances
    (relative 1e-8 on ω² plus eigh's own error 1e3·eps·ω²_max; shapes 1e-6, skipped for modes
    whose frequency is within 1e-6 of a neighbour, where shapes are not unique).
    """

    frequency: float
    shape: float
    frequency_ok: bool
    shape_ok: bool


def compare_bases(a: ModalBasis, b: ModalBasis, *,
                  omega_squared_max: float | None = None) -> BasisComparison:
    """Compare two bases with the same modes (e.g. TMM against the FE check).

    ``omega_squared_max`` (rad²/s²) is the largest ω² of the whole FE model, which sets eigh's
    absolute error; by default the largest of the compared modes (right for complete bases,
    too strict for truncated ones: pass it then).
    """
    if a.count != b.count or a.station_count != b.station_count:
        raise ValueError("bases of different size")
    wa, wb = a.frequencies[2:], b.frequencies[2:]
    if wa.size == 0:
        return BasisComparison(0.0, 0.0, True, True)
    rel = np.abs(wa / wb - 1.0)
    w2_max = max(float(np.max(wa)), float(np.max(wb))) ** 2
    if omega_squared_max is not None:
        w2_max = max(w2_max, float(omega_squared_max))
    allowed = CHECK_FREQUENCY_RTOL * wb**2 + 1e3 * np.finfo(float).eps * w2_max
    frequency_ok = bool(np.all(np.abs(wa**2 - wb**2) <= allowed))
    length = float(np.mean(np.diff(a.stations_x)))
    shape_a = np.concatenate([a.deflection[2:], a.slope[2:] * length], axis=1)
    shape_b = np.concatenate([b.deflection[2:], b.slope[2:] * length], axis=1)
    sign = np.sign(np.sum(shape_a * shape_b, axis=1))[:, None]
    diff = np.max(np.abs(shape_a - sign * shape_b), axis=1) / np.max(np.abs(shape_a), axis=1)
    gaps = np.full(wa.size, np.inf)
    if wa.size > 1:
        sep = np.diff(wa) / wa[1:]
        gaps[1:] = np.minimum(gaps[1:], sep)
        gaps[:-1] = np.minimum(gaps[:-1], sep)
    distinct = gaps > 1e-6
    # Shapes of long models inherit eigh's frequency error at the lowest modes: scale the
    # shape tolerance by the same factor where that error exceeds the plain tolerance.
    shape_allowed = CHECK_SHAPE_RTOL * np.maximum(1.0, allowed / (CHECK_FREQUENCY_RTOL * wb**2))
    shape_ok = bool(np.all(diff[distinct] <= shape_allowed[distinct]))
    return BasisComparison(float(np.max(rel)), float(np.max(diff)), frequency_ok, shape_ok)


def shapes_along(basis: ModeShapesLike, x: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """The mode shapes between the stations: deflection y_k(x) and slope ψ_k(x), each (K, n),
    at axial positions ``x`` (m from the nose tip), in the basis's units (kg^-½ and
    rad·m⁻¹·kg^-½ per unit modal coordinate).

    Between two stations the lumped beam is a massless uniform span under end loads only, so its
    deflection is exactly the cubic through the end deflections and slopes (cubic Hermite);
    beyond the end stations the free ends carry no moment and the body continues straight
    (y = y_end + (x − x_end) ψ_end). The slope is the cubic's derivative, continuous along the
    body, and its derivative ψ′ = M/EI is the curvature the deformed shape's aerodynamics see.
    """
    stations = np.asarray(basis.stations_x, dtype=float)
    deflection = np.asarray(basis.deflection, dtype=float)
    slope = np.asarray(basis.slope, dtype=float)
    points = np.asarray(x, dtype=float).ravel()
    y = np.empty((deflection.shape[0], points.size))
    psi = np.empty_like(y)
    before, after = points <= stations[0], points >= stations[-1]
    for mask, j in ((before, 0), (after, stations.size - 1)):
        y[:, mask] = deflection[:, j, None] + (points[mask] - stations[j]) * slope[:, j, None]
        psi[:, mask] = slope[:, j, None]
    inside = ~(before | after)
    if np.any(inside):
        j = np.clip(np.searchsorted(stations, points[inside], side="right") - 1, 0,
                    stations.size - 2)
        length = stations[j + 1] - stations[j]
        t = (points[inside] - stations[j]) / length
        h00, h10 = 2 * t**3 - 3 * t**2 + 1, t**3 - 2 * t**2 + t
        h01, h11 = -2 * t**3 + 3 * t**2, t**3 - t**2
        d00, d10 = (6 * t**2 - 6 * t) / length, 3 * t**2 - 4 * t + 1
        d01, d11 = (-6 * t**2 + 6 * t) / length, 3 * t**2 - 2 * t
        y0, y1 = deflection[:, j], deflection[:, j + 1]
        s0, s1 = slope[:, j], slope[:, j + 1]
        y[:, inside] = h00 * y0 + h10 * length * s0 + h01 * y1 + h11 * length * s1
        psi[:, inside] = d00 * y0 + d10 * s0 + d01 * y1 + d11 * s1
    return y, psi
