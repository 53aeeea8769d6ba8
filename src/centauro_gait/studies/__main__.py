"""``python -m centauro_gait.studies sweep STUDY.toml --out DIR ...``: the ``sweep`` command
(:mod:`.command`) with the CLI's error handling, until ``centauro-gait sweep`` is registered."""

from __future__ import annotations

import argparse
import sys

from .command import add_parser


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):
        self.exit(2, f"centauro-gait: error: {message} (see '{self.prog} --help')\n")


def main(argv: list[str] | None = None) -> int:
    from ..exceptions import CentauroGaitError

    try:
        parser = _Parser(prog="python -m centauro_gait.studies")
        sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
        add_parser(sub)
        try:
            args = parser.parse_args(argv)
        except SystemExit as exc:  # argparse: --help (0) or a usage error (2, one line)
            return exc.code if isinstance(exc.code, int) else 2
        return args.func(args)
    except CentauroGaitError as exc:
        print(f"centauro-gait: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("centauro-gait: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
