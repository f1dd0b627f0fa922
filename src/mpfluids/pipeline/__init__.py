"""File-to-file stages shared by ``mpfluids`` (cli.py) and the Snakemake scripts.

Each stage reads its inputs with :mod:`mpfluids.io`, calls the library (arrays in, arrays
and dataclasses out) and writes its outputs atomically. The command line and the workflow
call the same function, so they write the same bits.
"""

from __future__ import annotations
