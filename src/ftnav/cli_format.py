"""The help formatter every ``ftnav`` subcommand uses: each option's help ends with its default,
unless the text already says it or there is none to say."""

from __future__ import annotations

import argparse
from typing import NoReturn

__all__ = ["DefaultsHelpFormatter", "ArgumentParser"]


class DefaultsHelpFormatter(argparse.HelpFormatter):
    """Like ``argparse.ArgumentDefaultsHelpFormatter``, without ``(default: None)`` noise.

    >>> p = argparse.ArgumentParser(prog="x", formatter_class=DefaultsHelpFormatter)
    >>> _ = p.add_argument("--n", type=int, default=3, help="how many")
    >>> _ = p.add_argument("--out", default=None, help="a folder")
    >>> _ = p.add_argument("--seed", default=0, help="a seed (default: the scenario's)")
    >>> text = " ".join(p.format_help().split())
    >>> "how many (default: 3)" in text, "a folder (default" in text, text.count("default:")
    (True, False, 2)
    """

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if "default" in text.lower() or action.default in (None, False, argparse.SUPPRESS):
            return text
        if action.option_strings or action.nargs in (argparse.OPTIONAL, argparse.ZERO_OR_MORE):
            return text + " (default: %(default)s)"
        return text


class ArgumentParser(argparse.ArgumentParser):
    """argparse's parser whose usage errors are the one ftnav error line,
    ``ftnav: error: <command line>: REASON`` (exit status 2), like every other input error."""

    def error(self, message: str) -> NoReturn:
        import sys

        print(f"ftnav: error: <command line>: {' '.join(message.split())} (see {self.prog} --help)",
              file=sys.stderr)
        raise SystemExit(2)
