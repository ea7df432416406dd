"""The "What holds and what does not" prose of docs/RESULTS.md agrees with the generated
paper-reproduction tables above it.

Each claim is a pattern of the prose whose numbers are recomputed from the tables; a number of
the prose that no claim (or the short list of constants) covers fails the test, so a
regenerated table or an edited sentence cannot leave the prose behind.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

RESULTS = Path(__file__).resolve().parents[2] / "docs" / "RESULTS.md"
SCENES = [
    "Sim-3",
    "Sim-4",
    "Sim-5",
    "Sim-6",
    "Sim-7",
    "ATC (real)",
    "ATC (synthetic)",
    "THÖR (real)",
    "THÖR (synthetic)",
]
SIMS = SCENES[:5]
HIG_ENV_ROWS = ("Ours (N_C paper)", "Ours (N_C auto)", "Metric (N_C paper)", "Metric (N_C auto)")
# Numbers of the prose that are not read from the tables: document references and the nominal
# level of the coverage region.
CONSTANTS = ("DESIGN.md section 13", "DESIGN.md 8.6", "95 % region")

Table = dict[str, dict[str, str]]


def _text() -> str:
    return RESULTS.read_text(encoding="utf-8")


def _block(text: str) -> str:
    start = text.index("<!-- paper-reproduction:begin -->")
    return text[start : text.index("<!-- paper-reproduction:end -->")]


def _prose(text: str) -> str:
    start = text.index("What holds and what does not (read from the tables above")
    end = text.index("\n## ", start)
    return " ".join(text[start:end].split())


def _tables(block: str) -> dict[str, Table]:
    """Each table of the block under the line before it: row label -> column -> cell."""
    tables: dict[str, Table] = {}
    lines = block.splitlines()
    i = 0
    while i < len(lines):
        if lines[i].startswith("|") and i + 1 < len(lines) and lines[i + 1].startswith("|---"):
            title = next(t for t in reversed(lines[:i]) if t.strip()).strip().strip("*")
            header = [c.strip().replace("∅", "") for c in lines[i].strip().strip("|").split("|")]
            rows: Table = {}
            i += 2
            while i < len(lines) and lines[i].startswith("|"):
                cells = [c.strip() for c in lines[i].strip().strip("|").split("|")]
                rows[cells[0]] = dict(zip(header[1:], cells[1:], strict=True))
                i += 1
            tables[title] = rows
        else:
            i += 1
    return tables


def _find(tables: dict[str, Table], prefix: str, with_empty: bool) -> Table:
    suffix = " with h=()" if with_empty else " without h=()"
    found = [t for k, t in tables.items() if k.startswith(prefix) and suffix in k]
    assert len(found) == 1, f"one table '{prefix} ... {suffix}' expected, found {len(found)}"
    return found[0]


def _nums(cell: str) -> list[float]:
    return [float(x) for x in re.findall(r"-?\d+(?:\.\d+)?", cell)]


def _first(table: Table, row: str, col: str) -> float:
    return _nums(table[row][col])[0]


def _agrees(prose: str, value: float) -> bool:
    """`prose` is `value` written to the prose's number of decimals."""
    decimals = len(prose.split(".")[1]) if "." in prose else 0
    return abs(float(prose) - value) <= 0.5 * 10.0**-decimals + 1e-9


class Checker:
    def __init__(self) -> None:
        text = _text()
        self.block = _block(text)
        self.tables = _tables(self.block)
        self.prose = _prose(text)
        self.covered = [False] * len(self.prose)

    def claim(self, pattern: str, expected: list[float]) -> None:
        found = list(re.finditer(pattern, self.prose))
        assert len(found) == 1, f"the prose should say once: {pattern!r} (found {len(found)})"
        m = found[0]
        for k in range(m.start(), m.end()):
            self.covered[k] = True
        said = list(m.groups())
        assert len(said) == len(expected), pattern
        for s, e in zip(said, expected, strict=True):
            assert _agrees(s, e), f"prose says {s} where the tables give {e:g}: {m.group(0)!r}"

    def constant(self, phrase: str) -> None:
        start = self.prose.find(phrase)
        assert start >= 0, phrase
        for k in range(start, start + len(phrase)):
            self.covered[k] = True

    def uncovered_numbers(self) -> list[str]:
        out = []
        for m in re.finditer(r"\d+(?:\.\d+)?", self.prose):
            if not all(self.covered[m.start() : m.end()]):
                out.append(self.prose[max(0, m.start() - 30) : m.end() + 10])
        return out


def _range(table: Table, rows: list[str], cols: list[str]) -> list[float]:
    vals = [_first(table, r, c) for r in rows for c in cols if table[r][c] != "-"]
    return [min(vals), max(vals)]


def _hig(kind: str) -> list[str]:
    return [f"{kind} (N_C paper), hig-env", f"{kind} (N_C auto), hig-env"]


@pytest.fixture(scope="module")
def checker() -> Checker:
    return Checker()


def test_the_tables_are_found(checker: Checker) -> None:
    assert len(checker.tables) == 7
    for table in checker.tables.values():
        for row in table.values():
            assert list(row) == SCENES


def test_sparsity_claims(checker: Checker) -> None:
    med = _find(checker.tables, "Median measurements", with_empty=False)
    paper = "Ours, paper"
    checker.claim(
        r"a median of (\S+)-(\S+) measurements with the paper's model and (\S+)-(\S+) with the "
        r"default one",
        _range(med, ["Ours (N_C paper), hig-env"], SCENES)
        + _range(med, ["Ours (N_C auto), hig-env"], SCENES),
    )
    checker.claim(
        r"\(paper: (\d+) on Sim-3 and ATC, (\d+) on THÖR\)",
        [_first(med, paper, "Sim-3"), _first(med, paper, "THÖR (real)")],
    )
    assert _first(med, paper, "ATC (real)") == _first(med, paper, "Sim-3")
    checker.claim(
        r"the metric planner (\S+)-(\S+) \(paper: (\S+)-(\S+)\)",
        _range(med, _hig("Metric"), SCENES) + _range(med, ["Metric, paper"], SCENES),
    )
    # "Sparsity holds": the homotopic median is below the metric one on every scene.
    for model in ("N_C paper", "N_C auto"):
        for col in SCENES:
            ours = _first(med, f"Ours ({model}), hig-env", col)
            assert ours < _first(med, f"Metric ({model}), hig-env", col), (model, col)


def test_success_claims(checker: Checker) -> None:
    wo = _find(checker.tables, "Success rate", with_empty=False)
    wi = _find(checker.tables, "Success rate", with_empty=True)
    rows = _hig("Ours") + _hig("Metric")
    paper_rows = ["Ours, paper", "Metric, paper"]
    drop = _first(wo, "Ours, paper", "Sim-7")
    assert all(_first(wo, r, "Sim-7") > drop for r in _hig("Ours")), "the drop is seen"
    checker.claim(
        r"Success on the simulated scenes is (\S+)-(\S+) % without `\(\)` for both planners and "
        r"both models \(paper: (\S+)-(\S+) %; the paper's drop to (\S+) % on Sim-7 is not seen\) "
        r"and (\S+)-(\S+) % with `\(\)` \(paper: (\S+)-(\S+) %\)",
        _range(wo, rows, SIMS)
        + _range(wo, paper_rows, SIMS)
        + [drop]
        + _range(wi, rows, SIMS)
        + _range(wi, paper_rows, SIMS),
    )
    real, syn = "ATC (real)", "ATC (synthetic)"
    op, oa = _hig("Ours")
    mp, ma = _hig("Metric")
    checker.claim(
        r"homotopic planner succeeds on (\S+) % \(real\) / (\S+) % \(synthetic\) of the episodes "
        r"against the paper's (\S+) %; with the default model on (\S+) % / (\S+) % \(with `\(\)`: "
        r"(\S+) % / (\S+) % with the paper's model and (\S+) % / (\S+) % with the default one; "
        r"paper (\S+) %\)",
        [_first(wo, op, real), _first(wo, op, syn), _first(wo, "Ours, paper", real)]
        + [_first(wo, oa, real), _first(wo, oa, syn), _first(wi, op, real), _first(wi, op, syn)]
        + [_first(wi, oa, real), _first(wi, oa, syn), _first(wi, "Ours, paper", real)],
    )
    assert _first(wo, "Ours, paper", syn) == _first(wo, "Ours, paper", real)
    checker.claim(
        r"The metric planner is at (\S+)-(\S+) % without `\(\)` with either model \(paper (\S+) "
        r"%\); with `\(\)` at (\S+) % \(paper's model\) against (\S+) % \(default\) on the real "
        r"tracks, (\S+) % / (\S+) % on the synthetic ones \(paper (\S+) %\)",
        _range(wo, [mp, ma], [real, syn])
        + [_first(wo, "Metric, paper", real), _first(wi, mp, real), _first(wi, ma, real)]
        + [_first(wi, mp, syn), _first(wi, ma, syn), _first(wi, "Metric, paper", syn)],
    )


def test_ade_and_calibration_claims(checker: Checker) -> None:
    t = _find(checker.tables, "mean_ade_all", with_empty=False)
    real, syn = "ATC (real)", "ATC (synthetic)"
    checker.claim(
        r"ATC mean_ade_all from (\S+) to (\S+) m \(real\) and from (\S+) to (\S+) m \(synthetic\), "
        r"and the metric planner's from (\S+) to (\S+) m \(real\)",
        [
            _first(t, "Ours (N_C paper), ADE", real),
            _first(t, "Ours (N_C auto), ADE", real),
            _first(t, "Ours (N_C paper), ADE", syn),
            _first(t, "Ours (N_C auto), ADE", syn),
            _first(t, "Metric (N_C paper), ADE", real),
            _first(t, "Metric (N_C auto), ADE", real),
        ],
    )
    ratios = [
        _first(t, "Ours (N_C auto), ADE", c) / _first(t, "Metric (N_C auto), ADE", c)
        for c in SCENES
    ]
    checker.claim(
        r"with the default model the homotopic planner's mean_ade_all is (\S+)-(\S+) times the "
        r"metric one's on every scene",
        [min(ratios), max(ratios)],
    )
    cov = [("Ours (N_C paper), coverage mix. %", c) for c in (real, syn, "THÖR (real)")]
    cov += [("Ours (N_C auto), coverage mix. %", c) for c in (real, syn, "THÖR (real)")]
    checker.claim(
        r"covers (\S+) % \(real ATC\) / (\S+) % \(synthetic ATC\) / (\S+) % \(real THÖR\) of the "
        r"true positions with the paper's model, (\S+) / (\S+) / (\S+) % with the default one",
        [_first(t, r, c) for r, c in cov],
    )
    checker.claim(
        r"real ATC test tracks goes from (\S+) to (\S+) nats",
        [
            _first(t, "Ours (N_C paper), pred. loglik", real),
            _first(t, "Ours (N_C auto), pred. loglik", real),
        ],
    )


def test_runtime_and_thor_claims(checker: Checker) -> None:
    tabs = [_find(checker.tables, "mean_ade_all", with_empty=e) for e in (False, True)]
    walls = [_first(t, f"{r}, wall", c) for t in tabs for r in HIG_ENV_ROWS for c in SCENES]
    checker.claim(r"\(median (\S+)-(\S+) ms,", [min(walls), max(walls)])
    faster, slower = [], []
    for with_empty, t in enumerate(tabs):
        for model in ("N_C paper", "N_C auto"):
            for c in SCENES:
                ours, metric = (
                    _first(t, f"Ours ({model}), wall", c),
                    _first(t, f"Metric ({model}), wall", c),
                )
                (faster if metric > ours else slower).append(
                    (metric / ours, with_empty, model, c, ours, metric)
                )
    assert [s[1:4] for s in slower] == [(1, "N_C auto", "ATC (real)")]
    ratios = [f[0] for f in faster]
    checker.claim(
        r"faster than the metric one with the same model in (\d+) of the (\d+) columns "
        r"\((\S+)-(\S+) times\), not on real ATC with `\(\)` and the default model "
        r"\((\S+) against (\S+) ms\)",
        [
            len(faster),
            len(faster) + len(slower),
            min(ratios),
            max(ratios),
            slower[0][4],
            slower[0][5],
        ],
    )
    iterations = re.search(r"(\d+) iterations per replanning", checker.block)
    assert iterations is not None
    checker.claim(r"with (\d+) MCTS iterations per replanning", [float(iterations.group(1))])
    ep = checker.tables[
        next(k for k in checker.tables if k.startswith("Episodes, test trajectories"))
    ]
    thor = "THÖR (real)"
    checker.claim(
        r"The real THÖR test split has (\d+) trajectories in (\d+) classes \(the paper augments to "
        r"72 in (\d+) classes\), so its columns rest on (\d+) and (\d+) episodes",
        [
            _first(ep, "episodes (N), no ()", thor),
            _first(ep, "H, no ()", thor),
            _nums(ep["H, no ()"][thor])[1],
            _first(ep, "episodes (N), no ()", thor),
            _first(ep, "episodes (N), with ()", thor),
        ],
    )


def test_every_number_of_the_prose_is_checked(checker: Checker) -> None:
    test_sparsity_claims(checker)
    test_success_claims(checker)
    test_ade_and_calibration_claims(checker)
    test_runtime_and_thor_claims(checker)
    for phrase in CONSTANTS:
        checker.constant(phrase)
    assert checker.uncovered_numbers() == []
