"""Compare what pip would install today with the pinned set; exit 0 when they are the same.

Usage: ``python .ci/pinned_diff.py REPORT.json constraints/pinned.txt``, where the report is
``pip install --dry-run --ignore-installed --report REPORT.json -e ".[dev]"``: every
distribution the newest resolution installs, with its version. The project itself is left
out. Prints each difference (``name: pinned -> newest``) and exits 1 when there is one, 2 on
an unreadable input.
"""

from __future__ import annotations

import json
import re
import sys


def _name(raw: str) -> str:
    return re.sub(r"[-_.]+", "-", raw).lower()  # PEP 503 normalisation


def newest(report_path: str) -> dict[str, str]:
    """Name -> version of every distribution in a ``pip --dry-run --report`` file."""
    with open(report_path, encoding="utf-8") as file:
        report = json.load(file)
    return {_name(item["metadata"]["name"]): item["metadata"]["version"]
            for item in report["install"]}


def pinned(path: str) -> dict[str, str]:
    """Name -> version of a constraints file of ``name==version`` lines."""
    versions = {}
    with open(path, encoding="utf-8") as file:
        for line in file:
            line = line.split("#", 1)[0].strip()
            if line:
                name, version = line.split("==")
                versions[_name(name)] = version
    return versions


def main(report_path: str, pinned_path: str) -> int:
    """Print the differences; 0: none, 1: some, 2: an input could not be read."""
    try:
        today, pins = newest(report_path), pinned(pinned_path)
    except (OSError, ValueError, KeyError) as error:
        print(f"cannot compare the dependency sets: {error}", file=sys.stderr)
        return 2
    today.pop("quadcrawl", None)
    changed = sorted(set(today) | set(pins))
    lines = [f"{name}: {pins.get(name, '-')} -> {today.get(name, '-')}"
             for name in changed if today.get(name) != pins.get(name)]
    print("\n".join(lines) if lines else f"the newest resolution is the pinned set "
                                          f"({len(pins)} distributions, every version equal)")
    return 1 if lines else 0


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:3]))
