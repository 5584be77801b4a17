"""Conversions for the auxiliary topics of issue 7 (docs/interfaces.md), beside ``messages``.

``/launchdiv/vehicle/structure``: std_msgs/Float64MultiArray, dims ``station`` ×
``x_m,mass_kg,rotary_inertia_kg_m2,flexural_rigidity_aft_N_m2``: per station x_j (m from the nose
tip), m_j (kg), J_j (kg·m²) and EI (N·m²) of the span aft of it (0 at the last station, which
has none). Latched, published by modal_basis_node, so a bag carries the structure (the report's
Fig. 1 from the bag alone).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from launchdiv_ros import topics

FloatArray = NDArray[np.float64]


def structure_table(structure: Any) -> FloatArray:
    """(N, 4) rows x, m, J, EI aft of a structure (x, mass, rotary_inertia, flexural_rigidity)."""
    aft = np.append(np.asarray(structure.flexural_rigidity, dtype=float), 0.0)
    return np.column_stack([np.asarray(structure.x, dtype=float),
                            np.asarray(structure.mass, dtype=float),
                            np.asarray(structure.rotary_inertia, dtype=float), aft])


def structure_to_message(structure: Any) -> Any:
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
    """Float64MultiArray on STRUCTURE -> report.StructureTable; ValueError when malformed."""
    from launchdiv_ros.report import StructureTable

    dims = list(msg.layout.dim)
    labels = tuple(d.label for d in dims)
    if labels != topics.STRUCTURE_DIMS:
        raise ValueError(f"{topics.STRUCTURE} dims {labels}: must be {topics.STRUCTURE_DIMS}")
    rows, cols = int(dims[0].size), int(dims[1].size)
    data = np.asarray(msg.data, dtype=float)
    if cols != 4 or data.size != rows * cols or rows < 1:
        raise ValueError(f"{topics.STRUCTURE}: {data.size} values for {rows} × {cols}")
    return StructureTable.from_table(data.reshape(rows, cols))
