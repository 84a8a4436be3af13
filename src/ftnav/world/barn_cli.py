"""argparse helpers for commands that run BARN worlds (``ftnav suite barn``).

No printing here: the CLI module wires these into its parser and reports errors.
"""

from __future__ import annotations

import argparse

from ftnav.errors import InputError
from ftnav.world.barn import BARN_N_WORLDS, BARN_PUBLIC_TEST50, ENV_VAR

__all__ = ["barn_data_dir_argument", "barn_worlds_argument", "parse_world_selection"]


def barn_data_dir_argument(parser: argparse.ArgumentParser) -> None:
    """Add ``--data DIR`` (default: ``$FTNAV_BARN_DIR``; resolve it with ``find_barn_dir``).

    >>> p = argparse.ArgumentParser()
    >>> barn_data_dir_argument(p)
    >>> p.parse_args(["--data", "/x"]).data
    '/x'
    """
    parser.add_argument(
        "--data", metavar="DIR", default=None,
        help=f"BARN data folder (cylinders/, grids/, path_files/); default ${ENV_VAR}",
    )


def barn_worlds_argument(parser: argparse.ArgumentParser) -> None:
    """Add ``--worlds SPEC`` (``all``, ``test50``, or e.g. ``0-9,42``); parse with
    :func:`parse_world_selection`.

    >>> p = argparse.ArgumentParser()
    >>> barn_worlds_argument(p)
    >>> p.parse_args([]).worlds
    'all'
    """
    parser.add_argument(
        "--worlds", metavar="SPEC", default="all",
        help="worlds to run: all, test50 (0, 6, ..., 294) or a list like 0-9,42 (default all)",
    )


def parse_world_selection(spec: str) -> tuple[int, ...]:
    """World indices from ``all``, ``test50`` or comma-separated numbers and ranges ``a-b``.

    Sorted, without repeats.

    >>> parse_world_selection("3,0-2,2")
    (0, 1, 2, 3)
    >>> len(parse_world_selection("all")), parse_world_selection("test50")[:3]
    (300, (0, 6, 12))
    """
    text = str(spec).strip().lower()
    if text == "all":
        return tuple(range(BARN_N_WORLDS))
    if text == "test50":
        return BARN_PUBLIC_TEST50
    out: set[int] = set()
    for part in text.split(","):
        lo, dash, hi = part.strip().partition("-")
        if not lo.isdigit() or (dash and not hi.isdigit()):
            raise InputError(
                "--worlds", "worlds", f"expected all, test50 or e.g. 0-9,42; got {spec!r}"
            )
        a, b = int(lo), int(hi) if dash else int(lo)
        if not 0 <= a <= b < BARN_N_WORLDS:
            raise InputError("--worlds", "worlds", f"range {part.strip()!r} outside 0..299")
        out.update(range(a, b + 1))
    return tuple(sorted(out))
