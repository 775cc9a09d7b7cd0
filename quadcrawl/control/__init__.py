"""The FPFC controller (paper section 4): one pure step over a math backend."""

from quadcrawl.control.attitude import AttitudeLaw, AttitudeMode
from quadcrawl.control.fpfc import (
    INPUT_NAMES,
    OUTPUT_NAMES,
    STATE_NAMES,
    FpfcController,
    FpfcModel,
    FpfcSettings,
    fpfc_function,
    fpfc_step,
    initial_state,
    initial_state_function,
    pack_inputs,
    unpack_outputs,
)

__all__ = [
    "INPUT_NAMES",
    "OUTPUT_NAMES",
    "STATE_NAMES",
    "AttitudeLaw",
    "AttitudeMode",
    "FpfcController",
    "FpfcModel",
    "FpfcSettings",
    "fpfc_function",
    "fpfc_step",
    "initial_state",
    "initial_state_function",
    "pack_inputs",
    "unpack_outputs",
]
