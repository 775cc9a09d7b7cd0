"""``quadcrawl export``: the controller and leg kinematics as C (and NumPy) for a robot."""

from __future__ import annotations

import argparse
from pathlib import Path

from quadcrawl.cli.common import add_design_argument, add_json_argument, design_of, only_with


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register the arguments of ``quadcrawl export``."""
    add_design_argument(parser)
    parser.add_argument("--out", required=True, metavar="DIR",
                        help="output folder; nothing is written outside it and no file "
                             "quadcrawl did not generate is overwritten")
    parser.add_argument("--compile", action="store_true",
                        help="also build the shared library libquadcrawl.so")
    parser.add_argument("--compiler", metavar="CC", default=None,
                        help="C compiler for --compile (default: $CC, cc, gcc, clang)")
    add_json_argument(parser)


def run(args: argparse.Namespace) -> int:
    """Write the C sources, headers, Makefile, README and NumPy module (and compile)."""
    from quadcrawl.cli.common import print_result
    from quadcrawl.cli.progress import Progress
    from quadcrawl.export.compiler import compiler_path
    from quadcrawl.export.library import (
        LIBRARY_NAME,
        export_files,
        write_compiled,
        write_files,
    )
    from quadcrawl.output import check_folder, check_writable
    from quadcrawl.stability.design_gait import design_gait

    only_with("--compile", args.compile, compiler=args.compiler is not None)
    check_folder(args.out)
    if args.compile:  # refused before the sources are generated, not after
        check_writable([Path(args.out) / LIBRARY_NAME], verb="built")
        compiler_path(args.compiler)
    design = design_of(args)
    bar = Progress("export", 3, "steps")
    try:
        bar.update(0, "the gait (body sway)")
        gait = design_gait(design)
        bar.update(1, "the C sources (CasADi)")
        files = export_files(design, gait=gait)
        if args.compile:  # compiled before anything is written: both or nothing
            bar.update(2, "compiling libquadcrawl.so, then writing")
            paths = write_compiled(files, args.out, args.compiler)
        else:
            bar.update(2, "writing")
            paths = write_files(files, args.out)
        bar.update(bar.total, "done")
    finally:
        bar.close()
    if args.json:
        print_result("export", args.out, [p.name for p in paths], None,
                     compiled=bool(args.compile))
    else:
        for path in paths:
            print(path)
    return 0
