"""Generated code: CasADi C99 and NumPy of the kinematics, foot plan and FPFC step."""

from quadcrawl.export.codegen import c_sources, design_digest, exported_functions
from quadcrawl.export.compiler import CompilerNotFoundWarning, find_compiler
from quadcrawl.export.library import (
    CasadiFunctions,
    CompiledFunctions,
    ControllerFunctions,
    ModuleFunctions,
    build_library,
    export_files,
    load_functions,
    load_library,
    load_python_module,
    write_files,
)
from quadcrawl.export.python_module import generated_module

__all__ = [
    "CasadiFunctions",
    "CompiledFunctions",
    "CompilerNotFoundWarning",
    "ControllerFunctions",
    "ModuleFunctions",
    "build_library",
    "c_sources",
    "design_digest",
    "export_files",
    "exported_functions",
    "find_compiler",
    "generated_module",
    "load_functions",
    "load_library",
    "load_python_module",
    "write_files",
]
