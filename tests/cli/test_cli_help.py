"""Every command's ``--help`` states each parameter's range as its spec has it (open and closed ends)."""

import dataclasses
import re

import pytest

from mpfluids.cli import build_parser
from mpfluids.metrics.params import MeasureParams
from mpfluids.surface import ExtractParams


def help_text(command):
    sub = build_parser()._subparsers._group_actions[0].choices[command]
    # One line per option: argparse wraps help at the terminal width.
    return re.sub(r"\s+", " ", sub.format_help())


def flag_help(text, flag):
    """The help of one flag: from its name to the next option."""
    m = re.search(re.escape(flag) + r" [A-Z_0-9,.]+ (.*?)(?= --[a-z]|$)", text)
    assert m, flag
    return m.group(1)


@pytest.mark.parametrize("flag, expected", [
    ("--cell-size", "(> 0)"),            # open at 0, optional: no "null" on a command line
    ("--iso", "(>= 0 and < 1)"),         # closed at 0, open at 1
    ("--lambda", "(>= 0 and <= 1)"),
    ("--smoothing-weight", "(> 0 and <= 1)"),
    ("--eps", "(> 0 and <= 0.1)"),
    ("--k-r", "(>= 1)"),
    ("--n-eps", "(integer >= 0)"),
])
def test_extract_help_states_the_ranges_of_the_spec(flag, expected):
    assert expected in flag_help(help_text("extract"), flag)


@pytest.mark.parametrize("command, params", [("extract", ExtractParams), ("measure", MeasureParams)])
def test_every_bounded_parameter_has_its_bounds_in_the_help(command, params):
    text = help_text(command)
    for f in dataclasses.fields(params):
        md = f.metadata
        if md.get("minimum") is None and md.get("maximum") is None:
            continue
        h = flag_help(text, md.get("cli") or "--" + f.name.rstrip("_").replace("_", "-"))
        rng = re.search(r"\(((?:integer )?[<>]=? [^()]*)\)", h)
        assert rng, (f.name, h)
        parts = dict(re.findall(r"([<>]=?) (-?[0-9.e+]+)", rng.group(1)))
        if md.get("minimum") is not None:
            op = ">" if md.get("exclusive_minimum") else ">="
            assert float(parts[op]) == md["minimum"], (f.name, h)
        if md.get("maximum") is not None:
            op = "<" if md.get("exclusive_maximum") else "<="
            assert float(parts[op]) == md["maximum"], (f.name, h)
        assert len(parts) == (md.get("minimum") is not None) + (md.get("maximum") is not None), (f.name, h)


def test_top_level_help_and_an_unknown_command_import_no_numerics():
    """`mpfluids --help` (and a misspelt command) builds no sub-command's options, so it imports
    neither numpy nor numba (0.17 s as a whole process here, against 0.75 s when it did)."""
    import subprocess
    import sys

    code = ("import sys\nfrom mpfluids.cli import main\n"
            "for argv in (['--help'], ['extrakt']):\n"
            "    try:\n        main(argv)\n    except SystemExit:\n        pass\n"
            "print(sorted(m for m in ('numpy', 'numba', 'mpfluids.surface') if m in sys.modules))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip().splitlines()[-1] == "[]", r.stdout
    assert "invalid choice: 'extrakt'" in r.stderr
