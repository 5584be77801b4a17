"""Conversions between core results and the launchdiv messages: the public face.

One name space for every conversion, kept in modules by subject: :mod:`.arrays` (loads, modal
basis, structure), :mod:`.runs` (run info, verdicts), :mod:`.state` (the response sample) and
:mod:`.cdr` (the stream's serialized fast path), on :mod:`._common`. Both directions, no rclpy
at import: encoders build standard message objects (imported lazily); decoders are duck-typed, so
they read a live rclpy message, a replayed one or an object decoded offline by mcap-ros2-support
alike. A message that breaks the contract raises :class:`MalformedMessageError` naming the field
and the rule. Units: SI; angles in rad except the ``alpha_deg`` keys (degrees).
"""

from launchdiv_ros.interfaces._common import (
    MalformedMessageError,
    time_to_stamp,
    values_dict,
)
from launchdiv_ros.interfaces.arrays import (
    DecodedBasis,
    ReferenceQuantities,
    StructureTable,
    basis_from_messages,
    frequencies_from_message,
    frequencies_to_message,
    loads_from_message,
    loads_to_message,
    modal_matrices_from_message,
    modal_matrices_to_message,
    modes_from_message,
    modes_to_message,
    reference_from_message,
    reference_to_message,
    structure_from_message,
    structure_table,
    structure_to_message,
)
from launchdiv_ros.interfaces.cdr import (
    RawState,
    StateEncoder,
    StateParser,
    parse_state_cdr,
    raw_state_incidence,
)
from launchdiv_ros.interfaces.runs import (
    Progress,
    RunInfo,
    RunVerdict,
    SweepVerdict,
    progress_from_message,
    progress_to_message,
    run_info_from_message,
    run_info_to_message,
    run_verdict_from_status,
    status_level,
    status_to_message,
    sweep_from_message,
)
from launchdiv_ros.interfaces.state import (
    StateSample,
    state_from_message,
    state_incidence,
    state_time,
    state_to_message,
)

__all__ = [
    "DecodedBasis",
    "MalformedMessageError",
    "Progress",
    "RawState",
    "ReferenceQuantities",
    "RunInfo",
    "RunVerdict",
    "StateEncoder",
    "StateParser",
    "StateSample",
    "StructureTable",
    "SweepVerdict",
    "basis_from_messages",
    "frequencies_from_message",
    "frequencies_to_message",
    "loads_from_message",
    "loads_to_message",
    "modal_matrices_from_message",
    "modal_matrices_to_message",
    "modes_from_message",
    "modes_to_message",
    "parse_state_cdr",
    "progress_from_message",
    "progress_to_message",
    "raw_state_incidence",
    "reference_from_message",
    "reference_to_message",
    "run_info_from_message",
    "run_info_to_message",
    "run_verdict_from_status",
    "state_from_message",
    "state_incidence",
    "state_time",
    "state_to_message",
    "status_level",
    "status_to_message",
    "structure_from_message",
    "structure_table",
    "structure_to_message",
    "sweep_from_message",
    "time_to_stamp",
    "values_dict",
]
