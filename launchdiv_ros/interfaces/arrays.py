"""The latched arrays (std_msgs/Float64MultiArray): station loads, modal frequencies and shapes,
the lumped structure. Row-major, data_offset 0, the dim labels part of the contract
(docs/interfaces.md). Units: m, 1/rad, rad/s, kg, kg·m², N·m².
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from launchdiv_ros.core.loads import ModalAeroMatrices, StationLoads
from launchdiv_ros.interfaces import topics
from launchdiv_ros.interfaces._common import (
    FloatArray,
    MalformedMessageError,
    doubles,
    layout,
    read_multiarray,
)

if TYPE_CHECKING:
    from launchdiv_ros.core.modal import ModalBasisLike
    from launchdiv_ros.core.tmm import StructureLike


def loads_to_message(loads: StationLoads) -> Any:
    """StationLoads -> Float64MultiArray, dims station × (x m, C_Nα /rad, C_mα /rad)."""
    from std_msgs.msg import Float64MultiArray

    table = np.column_stack((loads.stations_x, loads.cn_alpha, loads.cm_alpha))
    msg = Float64MultiArray()
    msg.layout = layout(list(zip(topics.LOADS_DIMS, table.shape, strict=True)))
    msg.data = doubles(table.reshape(-1))
    return msg


def loads_from_message(
    msg: Any, reference_length: float, reference_area: float, mach: float = 0.0
) -> StationLoads:
    """Float64MultiArray on LOADS -> StationLoads.

    The message carries the per-station slopes only; d_ref (m), A_ref (m²) and the Mach number
    come from the vehicle the reader loaded (C_mα is normalised on λ·d_ref).
    """
    table, sizes = read_multiarray(msg, topics.LOADS, topics.LOADS_DIMS)
    if sizes[1] != len(topics.LOADS_FIELDS):
        raise MalformedMessageError(
            f"{topics.LOADS} dim[1].size = {sizes[1]}: must be {len(topics.LOADS_FIELDS)} "
            f"({topics.LOADS_DIMS[1]})"
        )
    if sizes[0] < 1:
        raise MalformedMessageError(f"{topics.LOADS} dim[0].size = 0: needs at least one station")
    x = table[:, 0]
    if np.any(np.diff(x) <= 0.0):
        raise MalformedMessageError(f"{topics.LOADS} x_m: must be strictly increasing")
    return StationLoads(
        stations_x=x,
        cn_alpha=table[:, 1],
        cm_alpha=table[:, 2],
        reference_area=float(reference_area),
        reference_length=float(reference_length),
        mach=float(mach),
    )


@dataclass(frozen=True, eq=False)
class DecodedBasis:
    """A modal basis read back from FREQUENCIES and MODES (duck-types core.modal.ModalBasis).

    stations_x (N,) m; frequencies ω_k (K,) rad/s; deflection y_jk (K, N) and slope ψ_jk (K, N)
    of the mass-normalised modes (per unit modal coordinate).
    """

    stations_x: FloatArray
    frequencies: FloatArray
    deflection: FloatArray
    slope: FloatArray

    @property
    def count(self) -> int:
        return int(self.frequencies.size)


def frequencies_to_message(frequencies: Any) -> Any:
    """ω_k (K,) rad/s -> Float64MultiArray, dim mode."""
    from std_msgs.msg import Float64MultiArray

    omega = np.asarray(frequencies, dtype=float).reshape(-1)
    msg = Float64MultiArray()
    msg.layout = layout([(topics.FREQUENCIES_DIMS[0], omega.size)])
    msg.data = doubles(omega)
    return msg


def frequencies_from_message(msg: Any) -> FloatArray:
    """Float64MultiArray on FREQUENCIES -> ω_k (K,) rad/s (finite, >= 0)."""
    omega, sizes = read_multiarray(msg, topics.FREQUENCIES, topics.FREQUENCIES_DIMS)
    if sizes[0] < 1:
        raise MalformedMessageError(f"{topics.FREQUENCIES}: needs at least one mode")
    if np.any(omega < 0.0):
        raise MalformedMessageError(f"{topics.FREQUENCIES} data: frequencies must be >= 0 rad/s")
    return omega


def modes_to_message(basis: ModalBasisLike) -> Any:
    """A modal basis -> Float64MultiArray, dims mode × station × (x m, deflection, slope)."""
    from std_msgs.msg import Float64MultiArray

    deflection = np.asarray(basis.deflection, dtype=float)
    slope = np.asarray(basis.slope, dtype=float)
    modes, stations = deflection.shape
    x = np.broadcast_to(np.asarray(basis.stations_x, dtype=float), (modes, stations))
    cube = np.stack((x, deflection, slope), axis=2)
    msg = Float64MultiArray()
    msg.layout = layout(list(zip(topics.MODES_DIMS, cube.shape, strict=True)))
    msg.data = doubles(cube.reshape(-1))
    return msg


def modes_from_message(msg: Any) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Float64MultiArray on MODES -> (stations_x (N,) m, deflection (K,N), slope (K,N))."""
    cube, sizes = read_multiarray(msg, topics.MODES, topics.MODES_DIMS)
    if sizes[2] != len(topics.MODES_FIELDS):
        raise MalformedMessageError(
            f"{topics.MODES} dim[2].size = {sizes[2]}: must be {len(topics.MODES_FIELDS)} "
            f"({topics.MODES_DIMS[2]})"
        )
    if sizes[0] < 1 or sizes[1] < 1:
        raise MalformedMessageError(f"{topics.MODES} sizes {sizes}: need modes and stations")
    x = cube[0, :, 0]
    if np.any(cube[:, :, 0] != x[None, :]):
        raise MalformedMessageError(f"{topics.MODES} x_m: must be the same stations in every mode")
    if np.any(np.diff(x) <= 0.0):
        raise MalformedMessageError(f"{topics.MODES} x_m: must be strictly increasing")
    return x.copy(), cube[:, :, 1].copy(), cube[:, :, 2].copy()


def basis_from_messages(frequencies_msg: Any, modes_msg: Any) -> DecodedBasis:
    """FREQUENCIES + MODES -> DecodedBasis; their mode counts must agree."""
    omega = frequencies_from_message(frequencies_msg)
    x, deflection, slope = modes_from_message(modes_msg)
    if deflection.shape[0] != omega.size:
        raise MalformedMessageError(
            f"{topics.MODES} has {deflection.shape[0]} modes: {topics.FREQUENCIES} has "
            f"{omega.size}"
        )
    return DecodedBasis(stations_x=x, frequencies=omega, deflection=deflection, slope=slope)


# --- the panel coupling's modal matrices ---------------------------------------------------------


def modal_matrices_to_message(matrices: ModalAeroMatrices) -> Any:
    """ModalAeroMatrices -> Float64MultiArray, dims mode × mode × (stiffness A_kl kg⁻¹·m⁻¹,
    plunge H_kl kg⁻¹), both per N of λ."""
    from std_msgs.msg import Float64MultiArray

    cube = np.stack((matrices.stiffness, matrices.plunge), axis=2)
    msg = Float64MultiArray()
    msg.layout = layout(list(zip(topics.MODAL_STIFFNESS_DIMS, cube.shape, strict=True)))
    msg.data = doubles(cube.reshape(-1))
    return msg


def modal_matrices_from_message(msg: Any, stations_x: Any) -> ModalAeroMatrices:
    """Float64MultiArray on MODAL_STIFFNESS -> the panel coupling's ModalAeroMatrices of the
    modal basis on ``stations_x`` (m; the message carries the matrices only)."""
    cube, sizes = read_multiarray(msg, topics.MODAL_STIFFNESS, topics.MODAL_STIFFNESS_DIMS)
    if sizes[2] != len(topics.MODAL_STIFFNESS_FIELDS):
        raise MalformedMessageError(
            f"{topics.MODAL_STIFFNESS} dim[2].size = {sizes[2]}: must be "
            f"{len(topics.MODAL_STIFFNESS_FIELDS)} ({topics.MODAL_STIFFNESS_DIMS[2]})")
    if sizes[0] < 1 or sizes[0] != sizes[1]:
        raise MalformedMessageError(f"{topics.MODAL_STIFFNESS} sizes {sizes[:2]}: must be "
                                    "mode × mode, at least one mode")
    return ModalAeroMatrices(stations_x=np.asarray(stations_x, dtype=float),
                             stiffness=cube[:, :, 0].copy(), plunge=cube[:, :, 1].copy(),
                             coupling="panel")


# --- the reference quantities of the slopes ------------------------------------------------------


class ReferenceQuantities(NamedTuple):
    """What the load slopes are normalised on: d_ref (m), A_ref (m²), and their Mach number."""

    reference_length: float
    reference_area: float
    mach: float


def reference_to_message(reference_length: float, reference_area: float, mach: float) -> Any:
    """d_ref (m), A_ref (m²), Mach -> Float64MultiArray on REFERENCE (one dim of 3)."""
    from std_msgs.msg import Float64MultiArray

    msg = Float64MultiArray()
    msg.layout = layout([(topics.REFERENCE_DIMS[0], 3)])
    msg.data = doubles([reference_length, reference_area, mach])
    return msg


def reference_from_message(msg: Any) -> ReferenceQuantities:
    """Float64MultiArray on REFERENCE -> ReferenceQuantities (d_ref, A_ref > 0, Mach ≥ 0)."""
    data, sizes = read_multiarray(msg, topics.REFERENCE, topics.REFERENCE_DIMS)
    if sizes != [3]:
        raise MalformedMessageError(f"{topics.REFERENCE}: {sizes[0]} values, must be 3")
    d_ref, a_ref, mach = (float(v) for v in data)
    if d_ref <= 0.0 or a_ref <= 0.0 or mach < 0.0:
        raise MalformedMessageError(f"{topics.REFERENCE} = ({d_ref!r}, {a_ref!r}, {mach!r}): "
                                    "d_ref and A_ref must be > 0, the Mach number >= 0")
    return ReferenceQuantities(d_ref, a_ref, mach)


# --- the lumped structure (Fig. 1 from a bag alone) ----------------------------------------------


@dataclass(frozen=True, eq=False)
class StructureTable:
    """The lumped structure as a bag carries it: x_j (m), m_j (kg), J_j (kg·m²) and the EI (N·m²)
    of the span aft of each station (0 at the last, which has none)."""

    x: FloatArray
    mass: FloatArray
    rotary_inertia: FloatArray
    flexural_rigidity: FloatArray  # one per span, N - 1

    def as_table(self) -> FloatArray:
        """(N, 4): x, m, J, EI aft (0 at the last station: no span), the topic's layout."""
        aft = np.append(self.flexural_rigidity, 0.0)
        return np.column_stack([self.x, self.mass, self.rotary_inertia, aft])

    @classmethod
    def from_table(cls, table: Any) -> StructureTable:
        rows = np.asarray(table, dtype=float)
        return cls(rows[:, 0].copy(), rows[:, 1].copy(), rows[:, 2].copy(), rows[:-1, 3].copy())


def structure_table(structure: StructureLike) -> FloatArray:
    """(N, 4) rows x, m, J, EI aft of a structure (x, mass, rotary_inertia, flexural_rigidity)."""
    aft = np.append(np.asarray(structure.flexural_rigidity, dtype=float), 0.0)
    return np.column_stack([np.asarray(structure.x, dtype=float),
                            np.asarray(structure.mass, dtype=float),
                            np.asarray(structure.rotary_inertia, dtype=float), aft])


def structure_to_message(structure: StructureLike) -> Any:
    """A vehicle structure -> Float64MultiArray on STRUCTURE (row-major, data_offset 0)."""
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension

    table = structure_table(structure)
    rows, cols = table.shape
    msg = Float64MultiArray()
    msg.layout.dim = [
        MultiArrayDimension(label=topics.STRUCTURE_DIMS[0], size=rows, stride=rows * cols),
        MultiArrayDimension(label=topics.STRUCTURE_DIMS[1], size=cols, stride=cols),
    ]
    msg.data = table.reshape(-1).tolist()
    return msg


def structure_from_message(msg: Any) -> Any:
    """Float64MultiArray on STRUCTURE -> StructureTable; ValueError when malformed."""
    dims = list(msg.layout.dim)
    labels = tuple(d.label for d in dims)
    if labels != topics.STRUCTURE_DIMS:
        raise ValueError(f"{topics.STRUCTURE} dims {labels}: must be {topics.STRUCTURE_DIMS}")
    rows, cols = int(dims[0].size), int(dims[1].size)
    data = np.asarray(msg.data, dtype=float)
    if cols != 4 or data.size != rows * cols or rows < 1:
        raise ValueError(f"{topics.STRUCTURE}: {data.size} values for {rows} × {cols}")
    return StructureTable.from_table(data.reshape(rows, cols))
