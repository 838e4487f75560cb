"""No run's figures in the package's docstrings or comments.

Docstrings and comments say what a thing is and why; measurements go to
validation/RESULTS.md next to the command that produced them, design decisions with their
evidence to docs/decisions.md. This test walks every module under hybrid/ (module, class
and function docstrings and the bare strings that document attributes, read with `ast`;
comments, read with `tokenize`) and fails, naming file:line, on text that reads as a
measurement: a measured percentage, a resolution followed by a result, a wall time, or
"measured" followed by figures.
"""
from __future__ import annotations

import ast
import io
import re
import tokenize
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "hybrid"

_NUMBER = r"(?<![\w.])[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?"

# A percentage is a result unless the clause states a setting: "default 3 %",
# "threshold = 5 %", "at most 2 %" (a tolerance or a bound is a parameter, not a run's figure).
_PERCENT = re.compile(_NUMBER + r"\s*(?:%|per\s?cent\b)", re.IGNORECASE)
_SETTING_BEFORE_PERCENT = re.compile(
    r"(?:default(?:s| is| of)?|threshold|tolerance|at most|at least|up to|within|below|above"
    r"|more than|less than|fraction|=|<=|>=|<|>)\s*(?:\(?\s*)$",
    re.IGNORECASE,
)
# "lambda/dx = 100 ... 0.7": a resolution statement followed in the same sentence by a
# decimal result ("lambda/dx = 100 gives 0.73"), as opposed to "lambda/dx = 50" alone.
_RESOLUTION_RESULT = re.compile(
    r"(?:lambda|d|L)\s*/\s*dx\s*=\s*\d+[^.;:]*?(?:gives|gave|reached|error|off by|against"
    r"|instead of)(?:\s+(?:is|of|was))?\s*[-+]?\d+\.\d+",
    re.IGNORECASE,
)
# A wall time: a number with a time unit in a clause that reads as a timing.
_TIME_UNIT = re.compile(_NUMBER + r"\s*(?:s|sec|seconds?|ms|us|microseconds?|milliseconds?|min|minutes?|hours?)\b")
_TIMING_WORDS = re.compile(
    r"\b(?:ran|runs? in|took|takes|cost(?:s|ing)?|wall|timed?|timing|faster|slower|instead of"
    r"|speed-?up|spent|per step|per call|wake-up)\b",
    re.IGNORECASE,
)
# A run table written out: three figures or more set side by side, "0.71 / 0.49 / 1.04".
_FIGURE_ROW = re.compile(r"[-+]?\d*\.\d+\s*%?\s*/\s*[-+]?\d*\.\d+\s*%?\s*/\s*[-+]?\d*\.\d+")
# "measured" (or "we measured", "measures") followed by figures in the same sentence.
_WITHIN_SENTENCE = r"(?:[^.;]|\.(?=\S))*?"
_MEASURED = re.compile(r"\bmeasured\b" + _WITHIN_SENTENCE + r"(?:\d+\.\d+|\d[\d,]*\d{3}\b|\d+\s*%)",
                       re.IGNORECASE)
# Two results set against each other: "0.730 against 0.710", "1,830 fits instead of 9,487",
# "0.00204 -> 0.000072".
_COMPARISON = re.compile(
    r"\d[\d,]*\.?\d*\s*(?:%|s|[a-z]+)?\s*(?:against|instead of|->|→)\s*\d[\d,]*\.?\d*",
    re.IGNORECASE,
)


def _clauses(text: str) -> list[str]:
    """The text cut at sentence and clause ends (a '.' that ends a sentence, ';', newlines joined)."""
    flat = " ".join(text.split())
    return [c for c in re.split(r"(?<=[a-z)\]%])[.;](?:\s|$)|;\s", flat) if c.strip()]


def _without_literal_blocks(text: str) -> str:
    """`text` without its reStructuredText literal blocks (the indented lines after a line
    ending in '::'): they show a format or an example session, not a run's result."""
    kept, literal_indent = [], None
    lines = text.splitlines()
    for i, line in enumerate(lines):
        indent = len(line) - len(line.lstrip())
        if literal_indent is not None:
            if not line.strip() or indent > literal_indent:
                continue
            literal_indent = None
        kept.append(line)
        if line.rstrip().endswith("::"):
            literal_indent = indent
    return "\n".join(kept)


def figures_in(text: str) -> list[str]:
    """The run figures `text` holds, each as the matched excerpt; empty when it holds none."""
    found: list[str] = []
    for clause in _clauses(_without_literal_blocks(text)):
        for match in _PERCENT.finditer(clause):
            if not _SETTING_BEFORE_PERCENT.search(clause[: match.start()]):
                found.append(match.group(0).strip())
        for pattern in (_RESOLUTION_RESULT, _MEASURED, _COMPARISON, _FIGURE_ROW):
            found.extend(m.group(0) for m in pattern.finditer(clause))
        if _TIMING_WORDS.search(clause):
            found.extend(m.group(0) for m in _TIME_UNIT.finditer(clause)
                         if not _is_parameter_time(clause, m))
    return found


def _is_parameter_time(clause: str, match: re.Match) -> bool:
    """A time that a setting states ("timeout = 5 s", "every 10 min"), not a run's duration."""
    before = clause[: match.start()].rstrip()
    return bool(re.search(r"(?:=|every|interval|timeout|after|default(?: is)?)\s*\(?$", before,
                          re.IGNORECASE))


def documentation_in(path: Path) -> list[tuple[int, str]]:
    """(line, text) of every docstring, attribute docstring and comment in one module."""
    source = path.read_text()
    texts: list[tuple[int, str]] = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant) \
                and isinstance(node.value.value, str):
            texts.append((node.lineno, node.value.value))
    for token in tokenize.generate_tokens(io.StringIO(source).readline):
        if token.type == tokenize.COMMENT:
            texts.append((token.start[0], token.string.lstrip("#")))
    return texts


def _join_comment_blocks(texts: list[tuple[int, str]]) -> list[tuple[int, str]]:
    """Consecutive comment lines read as one text, so a sentence spread over lines is seen whole."""
    joined: list[tuple[int, str]] = []
    for line, text in sorted(texts):
        if joined and joined[-1][0] + joined[-1][1].count("\n") + 1 == line and "\n" not in text:
            start, previous = joined[-1]
            joined[-1] = (start, previous + "\n" + text)
        else:
            joined.append((line, text))
    return joined


def offending(paths: list[Path]) -> list[str]:
    report = []
    for path in paths:
        for line, text in _join_comment_blocks(documentation_in(path)):
            for figure in figures_in(text):
                report.append(f"{path.relative_to(PACKAGE.parent)}:{line}: {figure!r}")
    return report


@pytest.mark.parametrize("text", [
    "Measured at lambda/dx = 100: E_k error 0.730 % against 0.710 % for pure SPH.",
    "the wave lost 5 % of its energy envelope by t = 10",
    "The coupled run took 64 s against 28 s for pure SPH.",
    "made 1,830 fits instead of 9,487 and ran 12.1 s instead of 14.2 s",
    "transverse-velocity noise 0.00204 -> 0.000072",
    "at lambda/dx = 100 the error is 0.73 in period",
    "we measured 0.0035 for the axis modulus",
    "a wake-up costs 67 us",
    "keeps 76 percent of the exact field's peak",
    "Measured on the channel (``validation/poiseuille_two_domains.py``): 1,830 fits",
    "coupled E_k 0.71 / 0.49 / 1.04 at 100 / 140 / 200",
])
def test_the_checker_finds_run_figures(text):
    assert figures_in(text), text


@pytest.mark.parametrize("text", [
    "drho/dt = -rho div u + delta h c0 D, with p = c0^2 (rho - rho0).",
    "Band threshold as a fraction of N0 (default 3 %).",
    "The taper rises from 0 to 1 as lambda goes over [0.5, 0.75].",
    "h/dx = 2 by default; the kernel radius is R = 2h.",
    "Time step dt in s; viscosity nu in m^2/s; stop_time = 10 s.",
    "Resolution lambda/dx = 50 (particles per wavelength).",
    "Seeds a band when its count falls more than 3 % below N0.",
    "Returns the measured period and the fitted decay rate.",
    "Writes a checkpoint every 10 min of wall time.",
    "See validation/RESULTS.md, section 'Standing wave, SPH coupled with FV'.",
    "One line per call::\n\n    t = 0.25 / 1 (25.0%)  step 120  wall 0:00:01\n\nA line at the end too.",
])
def test_the_checker_passes_what_a_docstring_may_say(text):
    assert not figures_in(text), figures_in(text)


def test_no_docstring_or_comment_in_the_package_holds_run_figures():
    found = offending(sorted(PACKAGE.rglob("*.py")))
    assert not found, "run figures in docstrings or comments (move them to " \
        "validation/RESULTS.md or docs/decisions.md):\n" + "\n".join(found)


DECISIONS = PACKAGE.parent / "docs" / "decisions.md"
README = PACKAGE.parent / "README.md"


def _decision_titles() -> list[str]:
    return [line[3:].strip() for line in DECISIONS.read_text().splitlines()
            if line.startswith("## ")]


def _github_anchor(title: str) -> str:
    """The anchor GitHub gives a heading: lower case, punctuation dropped, spaces to '-'."""
    return re.sub(r"[^\w\- ]", "", title.lower()).replace(" ", "-")


def test_every_pointer_into_the_decisions_names_a_section():
    titles = set(_decision_titles())
    pointer = re.compile(r'docs/decisions\.md,\s+"([^"]+)"')
    missing = []
    for path in sorted(PACKAGE.rglob("*.py")):
        for line, text in _join_comment_blocks(documentation_in(path)):
            flat = " ".join(text.replace("#", " ").split())
            missing += [f"{path.relative_to(PACKAGE.parent)}:{line}: {title!r}"
                        for title in pointer.findall(flat) if title not in titles]
    assert not missing, "pointers to no section of docs/decisions.md:\n" + "\n".join(missing)


def test_readme_links_into_the_decisions_resolve():
    anchors = {_github_anchor(title) for title in _decision_titles()}
    links = re.findall(r"\(docs/decisions\.md#([^)]+)\)", README.read_text())
    assert links, "README lists no decisions"
    assert not [link for link in links if link not in anchors], \
        [link for link in links if link not in anchors]
    assert _github_anchor("h = 2 dx by default, knowing") == "h--2-dx-by-default-knowing"
