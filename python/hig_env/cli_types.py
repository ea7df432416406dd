"""``argparse`` types of the command line: each turns a bad value into argparse's one-line
``error: argument --name: ...`` (exit code 2) instead of a traceback."""

from __future__ import annotations

import argparse
import os
from collections.abc import Callable, Sequence
from typing import Any

from .cli_parser import did_you_mean


def positive_int(text: str) -> int:
    """An integer >= 1."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {v}")
    return v


def non_negative_int(text: str) -> int:
    """An integer >= 0."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text!r}") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {v}")
    return v


def unit_fraction(text: str) -> float:
    """A number in [0, 1]."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number in [0, 1], got {text!r}") from None
    if not 0.0 <= v <= 1.0:
        raise argparse.ArgumentTypeError(f"must be in [0, 1] (a fraction), got {text}")
    return v


def existing_dir(text: str) -> str:
    """A folder that exists, named in UTF-8 (the core reads paths as UTF-8 text)."""
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:
        shown = os.fsencode(text).decode("utf-8", "backslashreplace")
        raise argparse.ArgumentTypeError(
            f"'{shown}' is not valid UTF-8 (the data readers take UTF-8 paths only): rename "
            "the folder or link to it from a UTF-8 name"
        ) from None
    if not os.path.isdir(text):
        what = "is not a folder" if os.path.exists(text) else "does not exist"
        raise argparse.ArgumentTypeError(f"{text!r} {what}")
    return text


def existing_file(text: str) -> str:
    """A file that exists (``.zip`` may be left out, as stable-baselines3 allows)."""
    if os.path.isfile(text) or os.path.isfile(text + ".zip"):
        return text
    raise argparse.ArgumentTypeError(f"file {text!r} does not exist")


def scene_name(text: str) -> str:
    """A built-in scene name, any case (``ATC`` = ``atc``)."""
    from ._core import Scene

    names = Scene.names()
    v = text.lower()
    if v not in names:
        raise argparse.ArgumentTypeError(
            f"unknown scene {text!r}{did_you_mean(v, names)}; known: {', '.join(names)} (any case)"
        )
    return v


def env_id(text: str) -> str:
    """A registered hig_env id (``HomotopicTracking-ATC-v0`` or ``hig_env:...``)."""
    import hig_env

    name = text.split(":")[-1]
    if name not in hig_env.ENV_IDS:
        raise argparse.ArgumentTypeError(
            f"unknown env id {text!r}{did_you_mean(name, hig_env.ENV_IDS)}; known: "
            f"{', '.join(hig_env.ENV_IDS)}"
        )
    return text


def comma_list(
    known: Sequence[str], what: str, lists: Sequence[tuple[str, Sequence[str]]] = ()
) -> Callable[[str], list[str]]:
    """A comma-separated, non-empty list of names from ``known``; an unknown name is named
    with the closest known ones. ``lists``: ``(label, names)`` pairs that the message shows
    instead of ``known`` (e.g. the policies of ``bench`` and of ``bench --multi``), each once."""

    def parse(text: str) -> list[str]:
        items = [x.strip() for x in text.split(",") if x.strip()]
        if not items:
            raise argparse.ArgumentTypeError(f"expected at least one {what}")
        bad = [x for x in items if x not in known]
        if bad:
            names = ", ".join(f"{x!r}{did_you_mean(x, known)}" for x in bad)
            shown = "; ".join(f"{label}: {', '.join(v)}" for label, v in lists) or (
                f"known: {', '.join(dict.fromkeys(known))}"
            )
            raise argparse.ArgumentTypeError(f"unknown {what} {names}; {shown}")
        if len(set(items)) != len(items):
            raise argparse.ArgumentTypeError(f"a {what} is named twice in {text!r}")
        return items

    parse.__name__ = what  # argparse names the type in its messages
    return parse


def policy_list(single: Sequence[str], multi: Sequence[str]) -> Callable[[str], list[str]]:
    """``bench --policies``: names of ``single`` (the single-robot bench) or of ``multi``
    (``bench --multi``); the message lists each command's policies once."""
    return comma_list(
        tuple(dict.fromkeys((*single, *multi))),
        "policy",
        (("bench", single), ("bench --multi", multi)),
    )


def gain_spec(text: str) -> str:
    """A gain as the core reads it (a name of :data:`hig_env.GAINS`, ``hybrid:<weight>``,
    ``gated:<weight>``, ``trajectory:<mu>[:<cost>]``)."""
    from .errors import InvalidArgumentError
    from .gains import GAINS, check_gain

    kind = text.split(":", 1)[0]
    if kind not in GAINS:
        raise argparse.ArgumentTypeError(
            f"unknown gain {text!r}{did_you_mean(kind, GAINS)}; known: {', '.join(GAINS)} "
            "(hybrid:<weight>, gated:<weight>, trajectory:<mu>[:<cost>] set their weights)"
        )
    try:
        return check_gain("gain", text)
    except InvalidArgumentError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def add_data_dir_arguments(p: argparse.ArgumentParser) -> None:
    """The commands' ``--data-dir`` and ``--test-data-dir`` (real data, as for
    :func:`hig_env.datasets.load`)."""
    p.add_argument(
        "--data-dir",
        default=None,
        type=existing_dir,
        help="real data folder (default $HIG_ENV_DATA, else synthetic data)",
    )
    p.add_argument(
        "--test-data-dir",
        default=None,
        type=existing_dir,
        help="real test trajectories from other files than --data-dir (other hours or days)",
    )


def key_value_pairs(pairs: Sequence[str] | None, what: str) -> dict[str, Any]:
    """``key=value`` strings (YAML values, e.g. ``t_len=50``, ``net_arch=[64, 64]``) as a dict;
    a pair without ``=`` or with an empty key is an error naming the option ``what``."""
    import yaml  # the train and ray extras

    out: dict[str, Any] = {}
    for pair in pairs or []:
        k, sep, v = pair.partition("=")
        if not sep or not k.strip():
            raise SystemExit(f"{what}: expected key=value, got {pair!r}")
        out[k.strip()] = yaml.safe_load(v)
    return out
