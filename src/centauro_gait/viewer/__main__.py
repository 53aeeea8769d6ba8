"""``python -m centauro_gait.viewer view DIR [--html FILE] ...``: the ``view`` command on its
own, with the command line's conventions (one-line errors, exit status 2; Ctrl-C 130)."""

from __future__ import annotations

import argparse
import signal
import sys

from ..exceptions import CentauroGaitError
from .command import add_parser

EXIT_USER, EXIT_INTERRUPTED = 2, 130


def _say(message: str) -> None:
    print(f"centauro-gait: {message}", file=sys.stderr)


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):
        self.exit(EXIT_USER, f"centauro-gait: error: {message} (see '{self.prog} --help')\n")


def main(argv: list[str] | None = None) -> int:
    parser = _Parser(prog="python -m centauro_gait.viewer")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    add_parser(sub)
    try:
        signal.signal(signal.SIGINT, signal.default_int_handler)
        args = parser.parse_args(argv)
        return args.func(args)
    except CentauroGaitError as exc:
        _say(f"error: {exc}")
        return EXIT_USER
    except KeyboardInterrupt:
        _say("interrupted")
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
