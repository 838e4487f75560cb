"""The --quick variants of the finite-volume validation scripts run and report their keys."""
import importlib.util
import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _script(name):
    spec = importlib.util.spec_from_file_location(f"fv_validation_{name}", ROOT / "validation" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.slow
@pytest.mark.parametrize("name, keys", [
    ("fv_taylor_green", ["order_u", "order_p", "max_div", "order_u_time", "order_p_time"]),
    ("fv_chimera", ["chimera_order", "chimera_mass_imbalance", "chimera_order_bilinear"]),
    ("fv_cavity", ["cavity_re100_umin_error"]),
    ("fv_convection", ["noise_growth_ab2_cfl9", "noise_growth_auto_cfl9", "tg_energy_excess_auto_cfl9",
                       "corrected_fraction_auto_cfl5"]),
    ("bench_fv", ["step_ms_256", "poisson_iterations_256", "poisson_setups_per_step"]),
])
def test_quick_variant_writes_results(tmp_path, name, keys):
    assert _script(name).main(["--quick", "--out", str(tmp_path)]) == 0
    results = json.loads((tmp_path / "results.json").read_text())
    for key in keys:
        assert key in results
    assert list(tmp_path.glob("*.md")) and list(tmp_path.glob("*.csv")) and list(tmp_path.glob("*.png"))
    if name == "fv_taylor_green":
        assert results["order_u"] >= 1.9 and results["order_p"] >= 1.9 and results["max_div"] < 1e-10
    if name == "fv_chimera":
        assert results["chimera_mass_imbalance"] < 1e-8
    if name == "fv_convection":
        assert float(results["noise_growth_auto_cfl9"]) <= 1.0 < float(results["noise_growth_ab2_cfl9"])
    if name == "bench_fv":
        assert results["poisson_setups_per_step"] == 0.0
