"""The API reference builds from the docstrings without a problem or a warning; a broken
docstring (no docstring, a cross-reference to nothing) fails the build."""
from __future__ import annotations

import inspect
import pkgutil
import re
import sys
import types
import warnings

import pytest

import hybrid
from hybrid import apidoc


@pytest.fixture(scope="module")
def reference() -> dict[str, str]:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return apidoc.build()


def test_the_reference_builds_without_warnings_and_covers_the_exports(reference):
    page = reference["hybrid.md"]
    for name in hybrid.__all__:
        if not name.startswith("__"):
            assert f"`{name}" in page, name
    assert "index.md" in reference


def test_every_subpackage_has_pages(reference):
    # discovered, not listed: a subpackage added later gets pages without a change here
    for info in pkgutil.iter_modules(hybrid.__path__, "hybrid."):
        if info.ispkg and not info.name.rsplit(".", 1)[-1].startswith("_"):
            assert any(name == f"{info.name}.md" or name.startswith(f"{info.name}.")
                       for name in reference), info.name


def test_the_pages_are_markdown_not_rest(reference):
    text = "\n".join(reference.values())
    assert ":class:`" not in text and ":func:`" not in text
    assert not re.search(r"(?<!`)``(?!`)", text)  # a reST literal left (fences are ```)


def _module_with(function: types.FunctionType, monkeypatch) -> None:
    module = types.ModuleType("hybrid.simulation._probe")
    function.__module__ = module.__name__
    setattr(module, function.__name__, function)
    module.__all__ = [function.__name__]
    monkeypatch.setitem(sys.modules, module.__name__, module)
    original = apidoc.discover_pages

    def discover():
        pages, problems = original()
        pages.append(apidoc.Page(module.__name__, "probe", [(function.__name__, function)]))
        return pages, problems

    monkeypatch.setattr(apidoc, "discover_pages", discover)


def test_a_reference_to_nothing_fails_the_build(monkeypatch):
    def probe() -> None:
        """Calls :func:`hybrid.simulation.no_such_function`."""

    _module_with(probe, monkeypatch)
    with pytest.raises(apidoc.ApiReferenceError, match="no_such_function"):
        apidoc.build()


def test_a_public_name_without_docstring_fails_the_build(monkeypatch):
    def undocumented() -> None:
        pass

    _module_with(undocumented, monkeypatch)
    with pytest.raises(apidoc.ApiReferenceError, match="undocumented: no docstring"):
        apidoc.build()


def test_references_relative_to_the_class_resolve():
    assert apidoc._resolves("run", "hybrid.simulation.runner.Simulation")
    assert apidoc._resolves("~hybrid.simulation.schedules.TimeInterval".lstrip("~"), "hybrid")
    assert not apidoc._resolves("runs", "hybrid.simulation.runner.Simulation")
    # an attribute set in __init__
    assert apidoc._resolves("hybrid.simulation.callbacks.Recorder.rows", "hybrid")


def test_the_command_writes_the_pages(tmp_path):
    assert apidoc.main([str(tmp_path / "api")]) == 0
    written = {path.name for path in (tmp_path / "api").glob("*.md")}
    assert {"index.md", "hybrid.md", "hybrid.simulation.md"} <= written
    assert inspect.cleandoc((tmp_path / "api" / "hybrid.md").read_text()).startswith("# `hybrid`")
