"""Options that mean something only with another are refused without it, one line, exit 2.

Before, ``hydraulics --terrain`` without ``--dynamic``, ``export --compiler`` without
``--compile``, ``simulate --seed`` on a terrain without randomness, ``report --duration``
without the simulation stage and ``sweep --workers`` with ``--scheduler`` ran as if the
option had not been given.
"""

from __future__ import annotations

import json

import pytest

from quadcrawl.cli import main
from quadcrawl.cli.common import only_with
from quadcrawl.errors import QuadcrawlError


@pytest.mark.parametrize("argv, flag, needed", [
    (["hydraulics", "--terrain", "paper-humps"], "--terrain", "--dynamic"),
    (["hydraulics", "--duration", "5"], "--duration", "--dynamic"),
    (["hydraulics", "--terrain", "flat", "--duration", "5"], "--terrain and --duration",
     "--dynamic"),
    (["export", "--compiler", "clang"], "--compiler", "--compile"),
    (["simulate", "--terrain", "flat", "--seed", "3"], "--seed", "a seeded terrain"),
    (["report", "--stages", "derive", "--duration", "5"], "--duration",
     "the simulation stage"),
])
def test_an_option_without_the_one_it_needs_is_refused(tmp_path, capsys, argv, flag, needed):
    out = tmp_path / "out"
    code = main([*argv, "--out", str(out), "--json"])
    captured = capsys.readouterr()
    assert code == 2
    line = captured.err.strip()
    assert "\n" not in line and f"{flag} appl" in line and f"only with {needed}" in line, line
    assert json.loads(captured.out)["command"] == argv[0]
    assert not out.exists() or not any(out.iterdir())  # refused before any work


def test_sweep_workers_and_scheduler_exclude_each_other(tmp_path, capsys):
    with pytest.raises(SystemExit) as info:
        main(["sweep", "study.toml", "--out", str(tmp_path), "--workers", "2",
              "--scheduler", "tcp://127.0.0.1:8786"])
    assert info.value.code == 2
    assert "not allowed with argument --workers" in capsys.readouterr().err


def test_a_seed_is_taken_where_the_terrain_uses_it():
    from quadcrawl.simulation.terrain import uses_seed

    assert uses_seed("rough") and uses_seed("random")
    assert not uses_seed("flat") and not uses_seed("paper-humps")


def test_only_with():
    only_with("--dynamic", True, terrain=True)
    only_with("--dynamic", False, terrain=False)
    with pytest.raises(QuadcrawlError) as info:
        only_with("--dynamic", False, terrain=True, duration=False)
    assert str(info.value) == ("--terrain applies only with --dynamic: add --dynamic, or "
                               "leave it out")
