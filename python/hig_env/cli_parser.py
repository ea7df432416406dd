"""The command line's parser behaviour, shared by every command: one-line errors with a
"did you mean" suggestion for a misspelt option, command or value, no prefix matching of
options (``--episode`` is not ``--episodes``), the program name the user typed and
``--version`` on every command."""

from __future__ import annotations

import argparse
import difflib
import os
import sys
from collections.abc import Iterable, Sequence
from typing import Any, NoReturn

__all__ = ["CommandParser", "add_version", "did_you_mean", "program_name"]

#: The console script's name (``[project.scripts]`` in pyproject.toml).
SCRIPT_NAME = "hig-env"


def did_you_mean(text: str, known: Iterable[str]) -> str:
    """`` (did you mean 'x'?)`` naming the known name closest to ``text`` by difflib's ratio
    ``2 M / (len(a) + len(b))`` (``M`` the matched characters) if it is >= 0.6, else ``""``."""
    close = difflib.get_close_matches(text, list(known), n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


def program_name(argv0: str | None = None) -> str:
    """The program as the user typed it: ``hig-env`` for the console script, else
    ``python -m hig_env`` (``argv0``: ``sys.argv[0]`` by default)."""
    name = os.path.basename(sys.argv[0] if argv0 is None else argv0)
    return SCRIPT_NAME if name in (SCRIPT_NAME, f"{SCRIPT_NAME}.exe") else "python -m hig_env"


def add_version(parser: argparse.ArgumentParser) -> None:
    """``--version``: print ``hig-env <version>`` and exit 0."""
    from ._core import __version__

    parser.add_argument(
        "--version",
        action="version",
        version=f"hig-env {__version__}",
        help="print the version and exit",
    )


class CommandParser(argparse.ArgumentParser):
    """``argparse.ArgumentParser`` for the commands (its sub-command parsers are of this
    class too):

    * an error is one line, ``<prog> [<command>]: error: <message> (see --help)``, exit
      status 2, without the usage block (which ``--help`` prints);
    * an unknown option is reported by the command it was given to, with the closest known
      options (``--polices``: did you mean ``--policies``?);
    * an invalid choice (a command name, ``--reward-mode``, ...) names the closest choices;
    * options are never matched by prefix (``allow_abbrev=False``).
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see --help)\n")

    def parse_args(  # type: ignore[override]
        self, args: Sequence[str] | None = None, namespace: argparse.Namespace | None = None
    ) -> argparse.Namespace:
        ns, extras = self.parse_known_args(args, namespace)
        if extras:
            parser = self._command_parser(ns)
            options = [o for a in parser._actions for o in a.option_strings]
            unknown = [x for x in extras if x.startswith("-")]
            hints = {x: did_you_mean(x.split("=", 1)[0], options) for x in unknown}
            hints = {x: h for x, h in hints.items() if h}
            message = f"unrecognized arguments: {' '.join(extras)}"
            if len(unknown) == 1 and hints:
                message += hints[unknown[0]]
            elif hints:
                message += "; " + "; ".join(f"{x}{h}" for x, h in hints.items())
            parser.error(message)
        return ns

    def _command_parser(self, ns: argparse.Namespace) -> argparse.ArgumentParser:
        """The (sub-)command parser the arguments went to."""
        parser: argparse.ArgumentParser = self
        while True:
            subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
            chosen = getattr(ns, subs[0].dest, None) if subs and subs[0].dest else None
            if not subs or chosen not in subs[0].choices:
                return parser
            parser = subs[0].choices[chosen]

    def _check_value(self, action: argparse.Action, value: Any) -> None:
        # argparse's check of ``choices=`` (a command name, --reward-mode, ...), with the
        # closest choices named.
        if action.choices is not None and value not in action.choices:
            choices = [str(c) for c in action.choices]
            raise argparse.ArgumentError(
                action,
                f"invalid choice: {value!r}{did_you_mean(str(value), choices)} "
                f"(choose from {', '.join(choices)})",
            )
