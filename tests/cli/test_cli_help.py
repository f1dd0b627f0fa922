"""Every command's ``--help`` states each parameter's range as its spec has it (open and closed ends).

The help is rendered as a user sees it (``python -m mpfluids.cli <command> --help`` in a
process of its own), for ``mpfluids`` itself and every sub-command the parser has.
"""

import re
import subprocess
import sys

import pytest

from mpfluids.cli import build_parser
from mpfluids.metrics.params import MeasureParams
from mpfluids.surface.params import ExtractParams

#: The parameter classes whose flags each command has.
PARAMS_OF = {"extract": [ExtractParams], "measure": [MeasureParams]}
COMMANDS = list(build_parser()._subparsers._group_actions[0].choices)
WIDE = {"COLUMNS": "400"}  # one line per option: argparse wraps at the terminal width


def rendered_help(*argv):
    import os

    r = subprocess.run([sys.executable, "-m", "mpfluids.cli", *argv, "--help"], capture_output=True, text=True,
                       env={**os.environ, **WIDE})
    assert r.returncode == 0, r.stderr
    return re.sub(r"\n[ \t]{20,}(?=\S)", " ", r.stdout)  # help continued on the next line: joined to its option


@pytest.fixture(scope="module")
def helps():
    return {c: rendered_help(c) for c in COMMANDS} | {"": rendered_help()}


def flag_help(text, flag):
    """The help of one flag: its line, from the flag to the end of the line."""
    m = re.search(r"^\s*" + re.escape(flag) + r"(?:[ ,].*)?$", text, re.M)
    assert m, flag
    return m.group(0)


#: A printed range: "(> 0)", "(>= 0 and < 1)", "(integer >= 1 and <= 16)".
RANGE = re.compile(r"\(((?:integer )?[<>]=? [^()]*)\)")
BOUND = re.compile(r"([<>]=?) (\S+?)(?= and |$)")


def test_there_are_the_four_commands():
    assert COMMANDS == ["simulate", "extract", "measure", "render"]


def test_top_level_help_lists_every_command(helps):
    for c in COMMANDS:
        assert re.search(rf"^\s+{c}\s+\S", helps[""], re.M), c


@pytest.mark.parametrize("flag, expected", [
    ("--cell-size", "(> 0)"),            # open at 0, optional: no "null" on a command line
    ("--iso", "(>= 0 and < 1)"),         # closed at 0, open at 1: [0, 1)
    ("--lambda", "(>= 0 and <= 1)"),     # [0, 1]
    ("--smoothing-weight", "(> 0 and <= 1)"),   # (0, 1]
    ("--eps", "(> 0 and <= 0.1)"),
    ("--k-r", "(>= 1)"),
    ("--n-eps", "(integer >= 0)"),
    ("--memory-budget-gib", "(> 0)"),
])
def test_extract_help_states_the_known_ranges(helps, flag, expected):
    assert expected in flag_help(helps["extract"], flag)


@pytest.mark.parametrize("flag, expected", [
    ("--subsamples", "(integer >= 1 and <= 16)"), ("--contact-level", "(>= 0 and <= 1)"),
    ("--free-surface-margin", "(>= 0)"), ("--normal-noise-samples", "(integer >= 1)"),
])
def test_measure_help_states_the_known_ranges(helps, flag, expected):
    assert expected in flag_help(helps["measure"], flag)


@pytest.mark.parametrize("command", COMMANDS)
def test_every_range_printed_is_its_specs_with_the_same_ends(helps, command):
    text = helps[command]
    specs = {s.flag: s for cls in PARAMS_OF.get(command, []) for s in cls.specs().values()}
    for flag, s in specs.items():
        h = flag_help(text, flag)
        ranges = RANGE.findall(h)
        if s.kind not in ("int", "float") or s.minimum is None and s.maximum is None:
            assert not ranges, (flag, h)  # a bool or a tuple has no numeric range, unbounded ones none
            continue
        assert len(ranges) == 1, (flag, h)
        printed = BOUND.findall(ranges[0])
        expected = [(op, value) for op, value in ((">", s.gt), (">=", s.ge), ("<", s.lt), ("<=", s.le))
                    if value is not None]
        assert [op for op, _ in printed] == [op for op, _ in expected], (flag, h)
        assert [float(v) for _, v in printed] == [float(v) for _, v in expected], (flag, h)
        assert ranges[0].startswith("integer ") == (s.kind == "int"), (flag, h)
    # Every range in the help belongs to a parameter flag (none left over from an old copy).
    n_ranges = sum(len(RANGE.findall(flag_help(text, f))) for f in specs)
    assert len(RANGE.findall(text)) == n_ranges, command


@pytest.mark.parametrize("command", COMMANDS + [""])
def test_no_bound_is_a_bool_formatted_as_a_number(helps, command):
    # The old bug: the bool `exclusive_minimum` printed as a bound, "(> 1, < 0)".
    for rng in RANGE.findall(helps[command]):
        for op, value in BOUND.findall(rng):
            float(value)  # a number, not "True"
        assert "," not in rng and "True" not in rng and "False" not in rng, rng
    for cls in PARAMS_OF.get(command, []):
        for s in cls.specs().values():
            for end in (s.gt, s.ge, s.lt, s.le):
                assert end is None or type(end) in (int, float), (s.name, end)


def test_help_and_argument_errors_import_no_numerics():
    """``--help`` of every command and an argument error (a bad value, a misspelt command) are
    answered from the specs: neither numpy nor numba is imported."""
    code = ("import sys\nfrom mpfluids.cli import main\n"
            f"for argv in ([['--help'], ['extrakt']] + [[c, '--help'] for c in {COMMANDS!r}]\n"
            "             + [['extract', 'x.h5', '--out', 'o', '--iso', '1.0'], ['extract', 'x.h5', '--out', 'o', "
            "'--iso', 'abc'], ['measure', 'x.h5', 'd', '--out', 'o', '--subsamples', '0']]):\n"
            "    try:\n        code = main(argv)\n    except SystemExit as e:\n        code = e.code\n"
            "    assert code == 2 or argv[-1] == '--help', (argv, code)\n"
            "print(sorted(m for m in ('numpy', 'numba', 'h5py', 'mpfluids.surface.extract') if m in sys.modules))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip().splitlines()[-1] == "[]", r.stdout
    assert "invalid choice: 'extrakt'" in r.stderr
    assert "mpfluids extract: error: --iso 1.0: allowed a finite number >= 0 and < 1\n" in r.stderr
    assert "mpfluids measure: error: --subsamples 0: allowed an integer >= 1 and <= 16 [points per axis]\n" in r.stderr
