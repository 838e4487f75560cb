"""Cases from outside the registry's own modules: a user's Python file (``hybrid run
FILE.py``, ``hybrid list FILE.py``), a registration module added to the package, scene
files, ``hybrid show``, and running a Case from Python."""
from __future__ import annotations

import json
import subprocess
import sys
import textwrap
import types
from pathlib import Path

import pytest

from hybrid.cases import registry
from hybrid.cli import main
from hybrid.output.hdf5 import read_checkpoint
from hybrid.simulation.case import Case, load_case_file, spec_from_function
from hybrid.simulation.run import run_case
from hybrid.cases.toy import ToyModel

TINY = Path(__file__).parent / "data" / "tiny_case.py"


def test_parameters_are_read_from_the_signature_and_the_declaration():
    spec = load_case_file(TINY)
    assert spec.name == "tiny" and spec.description.startswith("A tiny diffusing grid")
    assert [(p.name, p.kind, p.default) for p in spec.parameters] == [
        ("cells", int, 8), ("wind", float, 1.0), ("swirl", float, 0.0), ("label", str, "a"),
        ("upwind", bool, False)]
    assert spec.parameter("cells").maximum == 64 and spec.parameter("cells").unit == "cells"
    assert spec.default_stop_time == 0.1
    assert spec.validate({"cells": "12", "upwind": "yes"})["upwind"] is True
    with pytest.raises(ValueError, match=r"parameter 'cells' = '65' is outside the allowed "
                                         r"range \[4, 64\] cells"):
        spec.validate({"cells": "65"})
    with pytest.raises(ValueError, match="parameter 'wind' = 'fast' must be a number"):
        spec.validate({"wind": "fast"})


def test_a_plain_function_is_a_case_with_the_kinds_of_its_defaults():
    def channel(resolution=20, re: float = 5, walls=True) -> Case:
        return Case(name="channel", model=ToyModel())

    spec = spec_from_function(channel)
    assert [(p.name, p.kind, p.cli_flag) for p in spec.parameters] == [
        ("resolution", int, "resolution"), ("re", float, "re"), ("walls", bool, None)]
    assert spec.default_stop_time is None


@pytest.mark.parametrize("source, expected", [
    ("def f(n) -> Case: ...", "parameter 'n' has no default"),
    ("def f(n=[1]) -> Case: ...", "parameter 'n' = \\[1\\] is not an int, float, bool or str"),
    ("def f(**options) -> Case: ...", r"\*options is not allowed"),
    ("@declare_case(parameters=(Parameter('m', int, 1),))\ndef f(n=1): ...",
     r"declares parameters \['m'\] that are not in its signature"),
    ("@declare_case(parameters=(Parameter('n', int, 2),))\ndef f(n=1): ...",
     "declares default 2, the signature 1"),
    ("@declare_case(parameters=(Parameter('n', int, 1, minimum=3),))\ndef f(n=1): ...",
     r"parameter 'n' = 1 is outside the allowed range \[3, inf\]"),
    ("def helper(): ...", "defines no case function"),
    ("def f() -> Case: ...\ndef g() -> Case: ...", r"several case functions \(f, g\)"),
    ("raise RuntimeError('broken')", "failed to load: RuntimeError: broken"),
])
def test_bad_case_files_are_refused_by_name(source, expected, tmp_path):
    path = tmp_path / "bad_case.py"
    path.write_text("from hybrid.simulation.case import Case, Parameter, declare_case\n"
                    + source + "\n")
    with pytest.raises(ValueError, match=expected):
        load_case_file(path)


def test_a_function_named_case_is_the_case_of_its_file(tmp_path):
    path = tmp_path / "my_channel.py"
    path.write_text("from hybrid.cases.toy import ToyModel\n"
                    "from hybrid.simulation.case import Case\n"
                    "def lid(x, y, t): return 1.0\n"
                    "def case(cells: int = 8):\n"
                    "    return Case(name='channel', model=ToyModel(cells=cells))\n")
    spec = load_case_file(path)
    assert spec.name == "my-channel" and [p.name for p in spec.parameters] == ["cells"]
    with pytest.raises(ValueError, match="case function 'lid': parameter 'x' has no default"):
        load_case_file(f"{path}:lid")
    assert spec.build_case({"cells": "12"}).model.cells == 12


def test_a_case_file_runs_from_the_command_line_with_its_parameters(tmp_path, capsys):
    run_dir = tmp_path / "tiny"
    assert main(["run", str(TINY), "--set", "cells=12", "--set", "wind=2", "--out",
                 str(run_dir), "--quiet", "--no-vtu"]) == 0
    results = json.loads((run_dir / "results.json").read_text())
    assert results["case"] == "tiny" and results["status"] == "stop_time"
    assert results["time"] == pytest.approx(0.1, abs=1e-12)
    assert results["parameters"] == {"cells": 12, "wind": 2.0, "swirl": 0.0, "label": "a",
                                     "upwind": False}
    assert (run_dir / "checkpoint.h5").is_file()
    assert main(["run", str(TINY), "--set", "cells=100", "--out", str(tmp_path / "no")]) == 1
    assert "parameter 'cells' = '100' is outside the allowed range [4, 64] cells" in \
        capsys.readouterr().err
    assert not (tmp_path / "no").exists()


def test_a_case_file_restarts_from_its_checkpoint(tmp_path):
    run_dir = tmp_path / "tiny"
    assert main(["run", str(TINY), "--out", str(run_dir), "--max-steps", "2", "--quiet",
                 "--no-vtu"]) == 0
    assert main(["run", "--restart", str(run_dir / "checkpoint.h5"), "--quiet",
                 "--no-vtu"]) == 0
    results = json.loads((run_dir / "results.json").read_text())
    assert results["status"] == "stop_time" and results["case"] == "tiny"


def test_list_of_a_case_file_shows_its_parameters_as_a_built_ins(capsys):
    assert main(["list", str(TINY)]) == 0
    text = capsys.readouterr().out
    assert text.startswith("tiny: A tiny diffusing grid")
    assert "t_end" in text and "default 0.1 s, allowed (0, 1e+06]" in text
    assert "grid cells per side [cells]; default 8, allowed [4, 64]  (--set cells=...)" in text
    assert "wind; default 1.0, allowed [-inf, inf]" in text
    assert main(["list", "toy"]) == 0
    toy = capsys.readouterr().out
    assert "grid cells per side [cells]; default 16, allowed [4, 1024]  (--resolution)" in toy


def test_a_registration_module_added_to_the_package_is_listed(tmp_path, monkeypatch, capsys):
    (tmp_path / "extra_case.py").write_text(textwrap.dedent('''
        from hybrid.cases.registry import register_case
        from hybrid.simulation.case import Case, Parameter
        from hybrid.cases.toy import ToyModel

        @register_case("extra-toy", description="a case no central list names",
                       parameters=(Parameter("cells", int, 8, "cells", "", 4, 32,
                                             cli_flag="resolution"),), stop_time=0.05)
        def extra(cells: int = 8) -> Case:
            return Case(name="extra-toy", model=ToyModel(cells=cells))
    '''))
    import hybrid.cases

    monkeypatch.setattr(hybrid.cases, "__path__", [*hybrid.cases.__path__, str(tmp_path)])
    monkeypatch.setattr(registry, "_REGISTRY", dict(registry._REGISTRY))
    monkeypatch.setattr(sys, "modules", dict(sys.modules))
    registry.rediscover()
    assert "extra-toy" in registry.case_names()
    assert main(["list"]) == 0
    assert "extra-toy: a case no central list names" in capsys.readouterr().out
    assert main(["run", "extra-toy", "--resolution", "6", "--out", str(tmp_path / "run"),
                 "--quiet", "--no-vtu"]) == 0
    assert json.loads((tmp_path / "run" / "results.json").read_text())["parameters"] == \
        {"cells": 6}


def test_listing_the_cases_imports_no_solver():
    probe = ("import sys, hybrid.cli; from hybrid.cases.registry import list_cases; "
             "assert len(list_cases()) >= 7; "
             "print(sorted(m for m in ('numba', 'matplotlib', 'hybrid.sph', 'hybrid.fv', "
             "'scipy') if m in sys.modules))")
    result = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                            timeout=60)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "[]"


@pytest.mark.parametrize("out", ["/proc/hybrid-out", "{file}/below"])
def test_an_output_directory_that_cannot_be_made_is_refused_before_any_work(out, tmp_path,
                                                                             capsys):
    (tmp_path / "file").write_text("")
    out = out.format(file=tmp_path / "file")
    assert main(["run", "taylor-green", "--out", out]) == 1
    err = capsys.readouterr().err
    assert f"--out = '{out}' cannot be created" in err and "Traceback" not in err


def test_an_output_directory_without_write_permission_is_refused(tmp_path, capsys,
                                                                  monkeypatch):
    import tempfile

    def refuse(*args, **kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(tempfile, "mkdtemp", refuse)  # root may write anywhere
    assert main(["run", "toy", "--out", str(tmp_path / "run")]) == 1
    assert f"--out = '{tmp_path / 'run'}' cannot be created: Permission denied" in \
        capsys.readouterr().err


@pytest.fixture
def fake_setup(monkeypatch):
    """Stand-ins for ``hybrid.setup.scene_file.load_case`` and ``hybrid.setup.show
    .draw_scene`` that record their calls (the setup package owns the real ones)."""
    calls: dict[str, list] = {"load_case": [], "draw_scene": []}

    def load_case(path, overrides=None):
        calls["load_case"].append((Path(path), overrides))
        cells = int((overrides or {}).get("cells", "8"))
        return Case(name="scene", model=ToyModel(cells=cells), parameters={"cells": cells},
                    scene={"regions": ["toy"]}, stop_time=0.05)

    def draw_scene(scene, path):
        calls["draw_scene"].append((scene, Path(path)))
        Path(path).write_bytes(b"png")
        return Path(path)

    for name, attributes in (("hybrid.setup", {}), ("hybrid.setup.scene_file",
                                                    {"load_case": load_case}),
                             ("hybrid.setup.show", {"draw_scene": draw_scene})):
        module = types.ModuleType(name)
        module.__dict__.update(attributes)
        monkeypatch.setitem(sys.modules, name, module)
    return calls


def test_a_scene_file_runs_through_the_setup_layers_loader(fake_setup, tmp_path):
    scene = tmp_path / "tank.toml"
    scene.write_text("# read by hybrid.setup.scene_file\n")
    run_dir = tmp_path / "run"
    assert main(["run", str(scene), "--set", "cells=12", "--out", str(run_dir), "--quiet",
                 "--no-vtu"]) == 0
    assert fake_setup["load_case"] == [(scene, {"cells": "12"})]
    results = json.loads((run_dir / "results.json").read_text())
    assert results["case"] == "tank" and results["parameters"] == {"cells": 12}
    assert results["time"] == pytest.approx(0.05, abs=1e-12)
    assert main(["run", "--restart", str(run_dir / "checkpoint.h5"), "--t-end", "0.1",
                 "--quiet", "--no-vtu"]) == 0
    assert fake_setup["load_case"][-1] == (scene.resolve(), {"cells": "12"})
    assert read_checkpoint(run_dir / "checkpoint.h5").metadata["overrides"] == {"cells": "12"}


def test_show_draws_the_scene_of_a_case(fake_setup, tmp_path, capsys):
    scene = tmp_path / "tank.toml"
    scene.write_text("")
    picture = tmp_path / "tank.png"
    assert main(["show", str(scene), "--out", str(picture)]) == 0
    assert fake_setup["draw_scene"] == [({"regions": ["toy"]}, picture)]
    assert main(["show", "toy", "--out", str(tmp_path / "toy.png")]) == 1
    assert "case 'toy' has no scene to show" in capsys.readouterr().err


def test_scene_files_and_show_without_the_setup_layer(tmp_path, capsys, monkeypatch):
    # as if not installed (its modules too: an earlier test may have imported them)
    for name in ("hybrid.setup", "hybrid.setup.scene_file", "hybrid.setup.show"):
        monkeypatch.setitem(sys.modules, name, None)
    scene = tmp_path / "tank.toml"
    scene.write_text("")
    assert main(["run", str(scene), "--out", str(tmp_path / "run")]) == 1
    assert "needs hybrid.setup.scene_file, which this installation does not have" in \
        capsys.readouterr().err
    assert main(["show", "toy"]) == 1
    assert "needs hybrid.setup.show" in capsys.readouterr().err
    assert main(["run", str(tmp_path / "missing.toml")]) == 1
    assert f"scene file '{tmp_path / 'missing.toml'}' does not exist" in capsys.readouterr().err
    assert not (tmp_path / "run").exists()


def test_run_case_from_python_writes_the_command_lines_outputs(tmp_path):
    case = registry.get_case("toy").build_case({})
    result = run_case(case, tmp_path / "toy", t_end=0.2, export_vtu=False)
    assert result.status == "stop_time" and result.simulation.time == pytest.approx(0.2)
    for name in ("results.json", "results.md", "history.csv", "checkpoint.h5", "report.md",
                 "diagnostics.png", "fields.png"):
        assert (tmp_path / "toy" / name).is_file(), name
    assert result.results["report"]["max_amplitude_error"] < 5e-3
    with pytest.raises(ValueError, match=r"--snapshot-interval = 1 is outside the allowed "
                                         r"range \(0, 0.2\]"):
        run_case(case, tmp_path / "again", t_end=0.2, snapshot_interval=1)


def test_instability_bounds_are_half_the_sound_speed_of_every_sph_part():
    from types import SimpleNamespace as Part

    from hybrid.simulation.case import sound_speed_bounds

    def sph(c0):
        return Part(params=Part(c0=c0))

    assert sound_speed_bounds(sph(10.0)) == {"u": (-5.0, 5.0), "v": (-5.0, 5.0)}
    assert sound_speed_bounds(Part(sph=sph(4.0), fv=object())) == \
        {"sph.u": (-2.0, 2.0), "sph.v": (-2.0, 2.0)}
    assert sound_speed_bounds(Part(domains=[("upper", sph(2.0)), ("lower", sph(6.0))])) == {
        "upper.u": (-1.0, 1.0), "upper.v": (-1.0, 1.0),
        "lower.u": (-3.0, 3.0), "lower.v": (-3.0, 3.0)}
    assert sound_speed_bounds(ToyModel()) == {}
    declared = Case(name="x", model=sph(10.0), instability_bounds={"u": (None, 1.0)})
    assert declared.bounds() == {"u": (None, 1.0)}
