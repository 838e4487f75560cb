"""Every interface / coupling validation script runs its --quick variant and writes the
figures its issue names (the numbers themselves are checked by the full runs)."""
from __future__ import annotations

import importlib.util
import json
import math
from pathlib import Path

import pytest

VALIDATION = Path(__file__).resolve().parents[1] / "validation"


def _script(name: str):
    spec = importlib.util.spec_from_file_location(name.replace(".py", ""), VALIDATION / name)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _run(script: str, out: Path, *extra: str) -> dict:
    module = _script(script)
    assert module.main(["--quick", "--out", str(out), *extra]) == 0
    return json.loads((out / "results.json").read_text())


def test_channel_sph_fv_quick(tmp_path):
    results = _run("channel_sph_fv.py", tmp_path)
    for key in ("channel_sph_fv_u_error_sph_16", "channel_sph_fv_u_error_fv_16",
                "channel_sph_fv_u_error_sph", "channel_sph_fv_u_error_fv",
                "channel_sph_fv_max_band_lack", "channel_sph_fv_mass_drift",
                "channel_sph_fv_flux_mismatch", "channel_sph_fv_pressure_variance_16",
                "channel_sph_fv_wall_s_16"):
        assert math.isfinite(results[key]), key
    assert results["channel_sph_fv_status_16"] == "reached t_end"
    for name in ("profiles.png", "errors.png", "channel_sph_fv.md"):
        assert (tmp_path / name).is_file(), name


def test_poiseuille_quick(tmp_path):
    results = _run("poiseuille.py", tmp_path)
    for key in ("interface_fraction", "packing_fraction", "max_count_lack_after_correction"):
        assert math.isfinite(results[key]), key
    assert results["max_count_lack_after_correction"] <= 0.03
    assert (tmp_path / "table1.md").is_file() and (tmp_path / "mid_channel_velocity.png").is_file()


def test_taylor_green_interfaces_quick(tmp_path):
    results = _run("taylor_green_interfaces.py", tmp_path)
    # a short run: B stays close to A from the start
    assert 0 <= results["tg_interface_vs_periodic_l2"] < 0.05
    assert (tmp_path / "vorticity.png").is_file() and (tmp_path / "cuts.png").is_file()


@pytest.mark.slow
def test_standing_wave_fv_quick(tmp_path):
    results = _run("standing_wave_fv.py", tmp_path)
    for key in ("fv_coupled_ke_error_finest", "fv_coupled_enstrophy_error_finest",
                "fv_coupled_ke_order", "coupled_vs_sph_time_ratio", "exchange_fraction",
                "long_run_periods"):
        assert key in results, key
    assert results["long_run_periods"] == pytest.approx(2.0)
    assert (tmp_path / "time_to_accuracy.png").is_file()


@pytest.mark.slow
def test_standing_wave_two_domains_quick_and_single_domain_period_fit(tmp_path):
    results = _run("standing_wave_two_domains.py", tmp_path / "quick")
    for key in ("table3_16_16", "table4_16_16", "single_16", "period_error_sensitivity",
                "single_16_k_sigma_squared", "table3_16_16_wall_time_s"):
        assert math.isfinite(results[key]), key
    assert (tmp_path / "quick" / "kinetic_energy.png").is_file()
    # single domains only, long enough for three E_k minima: the period error's fit in
    # (k sigma)^2 has the smoothing's sign (a smoothed restoring force lengthens the period)
    spec = importlib.util.spec_from_file_location("standing_wave_two_domains",
                                                  VALIDATION / "standing_wave_two_domains.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    out = tmp_path / "singles"
    assert module.main(["--rows", "16x16,32x32", "--tables", "none", "--t-end", "4",
                        "--out", str(out)]) == 0
    results = json.loads((out / "results.json").read_text())
    assert "table3_16_16" not in results
    assert results["single_16_k_sigma_squared"] == pytest.approx(4 * results["single_32_k_sigma_squared"])
    assert results["single_period_smoothing_coefficient"] > 0
    assert (out / "period_fit.png").is_file()
    with pytest.raises(SystemExit):
        module.main(["--tables", "none", "--no-single", "--out", str(out)])


@pytest.mark.slow
def test_poiseuille_two_domains_quick(tmp_path):
    """The sub-cycling cost is written in --quick too, with its floor: the inner domain's
    share of the fine particles, below one."""
    results = _run("poiseuille_two_domains.py", tmp_path, "--workers", "1")
    assert results["subcycling_cost_ratio"] > 0
    assert 0 < results["subcycling_fine_particle_fraction"] < 1
    cost = results["subcycling_cost"]
    assert cost["inner_step_s"] > 0 and cost["outer_step_s"] > 0
    # the default refit shift lets the sub-cycled stages reuse held MLS fits
    assert cost["mls_fits"] > 0 and cost["mls_fit_reuses"] > 0
    assert (tmp_path / "subcycling_cost.md").is_file()
    # a narrower slab holds fewer of the fine particles
    fractions = results["subcycling_fine_particle_fraction_by_slab_width"]
    # the headline is the narrowest slab's; Table II's (width 1) is reported beside it
    assert results["subcycling_fine_particle_fraction"] == fractions["0.75"] < fractions["1"]
    ratios = results["subcycling_cost_ratio_by_slab_width"]
    assert ratios["0.75"] == results["subcycling_cost_ratio"]
    assert ratios["1"] == results["subcycling_cost_ratio_table2_slab"]


def test_time_at_error_follows_the_cost_accuracy_front():
    spec = importlib.util.spec_from_file_location("standing_wave_fv", VALIDATION / "standing_wave_fv.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    at = module.sph_time_at_error
    # a power law t = 10 e^-2 through three runs: exact inside and past them
    errors, times = [4.0, 2.0, 1.0], [0.625, 2.5, 10.0]
    assert at(errors, times, 1.5) == pytest.approx(10.0 / 1.5 ** 2)
    assert at(errors, times, 0.5) == pytest.approx(40.0)
    # a target the cheapest run meets costs that run's time
    assert at(errors, times, 8.0) == pytest.approx(0.625)
    # a slower, less accurate run is off the front and changes nothing
    assert at(errors + [3.0], times + [50.0], 1.5) == pytest.approx(10.0 / 1.5 ** 2)
    assert at(errors + [3.0], times + [50.0], 0.5) == pytest.approx(40.0)


def test_a_cost_slab_that_does_not_fit_is_refused_before_any_run(tmp_path, capsys):
    spec = importlib.util.spec_from_file_location("poiseuille_two_domains",
                                                  VALIDATION / "poiseuille_two_domains.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    with pytest.raises(SystemExit):
        module.main(["--rows", "A", "--cost-slab-widths", "0.25,1.0", "--out", str(tmp_path / "run")])
    assert "slab_width=0.25: the slab must span at least two outer kernel radii" in capsys.readouterr().err
    assert not (tmp_path / "run").exists()


def test_cylinder_channel_quick(tmp_path):
    results = _run("cylinder_channel.py", tmp_path, "--case", "both")
    assert results["st1_status_10"] == "reached t-end"
    for key in ("st1_cd_10", "st1_cl_10", "st1_dp_10", "st1_wall_per_time_10", "st1_max_band_lack_10",
                "st1_mass_drift_10", "st1_surface_cd_10", "st1_cost_ratio_vs_sph_channel"):
        assert math.isfinite(results[key]), key
    assert results["st1_max_band_lack_10"] <= 0.03
    assert results["st1_stage_seconds_10"]["sph.rhs"] > 0 and results["st1_stage_seconds_10"]["fv.poisson"] > 0
    for tag in ("st1", "st2"):
        for key in ("seeded", "mass_in", "mass_out", "mass_net_in", "mass_record_mismatch", "wall_s"):
            assert math.isfinite(results[f"{tag}_{key}_10"]), (tag, key)
    # a quick 2D-2 holds no shedding period: NaN, and the status says why
    assert "too little signal" in results["st2_status_10"]
    for key in ("st2_cd_max_10", "st2_cl_max_10", "st2_strouhal_10", "st2_dp_10"):
        assert math.isnan(float(results[key])), key  # results.json writes NaN as "nan"
    assert results["st2_periods_10"] == 0
    assert results["st2_windows_10"] == []  # its one sample (t = 0.05) makes no window
    for name in ("cylinder_channel.md", "cylinder_channel_2d2.md", *results["figures"]):
        assert (tmp_path / name).is_file(), name
    assert {"vorticity_st1_10.png", "coefficients_time_st2.png", "coefficients_resolution_st2.png"} <= set(results["figures"])


def test_cylinder_channel_resumes_a_run_as_if_uninterrupted(tmp_path, capsys):
    """A run to t = 0.02 continued by --resume to 0.05 gives the history of one run to 0.05,
    sample for sample, bit for bit; a resume with other case options or to a time already
    reached is refused before any work."""
    module = _script("cylinder_channel.py")
    common = ["--resolutions", "10", "--um", "0.1", "--sample", "0.01", "--max-wall", "60"]
    first, resumed, whole = tmp_path / "first", tmp_path / "resumed", tmp_path / "whole"
    assert module.main([*common, "--t-end", "0.02", "--out", str(first)]) == 0
    assert module.main([*common, "--t-end", "0.05", "--resume", str(first), "--out", str(resumed)]) == 0
    assert module.main([*common, "--t-end", "0.05", "--out", str(whole)]) == 0
    before = (first / "history_10.csv").read_text().splitlines()
    after = (resumed / "history_10.csv").read_text().splitlines()
    assert len(after) > len(before) >= 2
    assert after == (whole / "history_10.csv").read_text().splitlines()
    results = json.loads((resumed / "results.json").read_text())
    assert results["st1_wall_s_10"] > json.loads((first / "results.json").read_text())["st1_wall_s_10"]
    capsys.readouterr()
    with pytest.raises(SystemExit):
        module.main([*common, "--t-end", "0.05", "--c0-over-um", "20", "--resume", str(first),
                     "--out", str(tmp_path / "third")])
    assert "other options" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        module.main([*common, "--t-end", "0.02", "--resume", str(first), "--out", str(tmp_path / "fourth")])
    assert "must exceed the time" in capsys.readouterr().err
    assert not (tmp_path / "third").exists() and not (tmp_path / "fourth").exists()


def test_cylinder_channel_warm_starts_from_another_runs_flow(tmp_path, capsys):
    """A run under a narrower kernel started from another run's flow: its history starts at
    that run's end, its wall time per unit of flow time counts its own part; continued by
    --resume it gives the history of one warm-started run, bit for bit. Other layout options,
    another FV hole, or --resume with it are refused."""
    module = _script("cylinder_channel.py")
    common = ["--resolutions", "10", "--um", "0.1", "--sample", "0.01", "--max-wall", "60"]
    narrow = ["--sph", "h_over_dx=1.5", "--fv", "overlap=0.05"]  # the default overlap at h = 2 dx
    first, warm, resumed, whole = (tmp_path / name for name in ("first", "warm", "resumed", "whole"))
    assert module.main([*common, "--t-end", "0.02", "--out", str(first)]) == 0
    start = json.loads((first / "results.json").read_text())["st1_t_reached_10"]
    assert module.main([*common, *narrow, "--t-end", "0.3", "--warm-start", str(first), "--out", str(warm)]) == 0
    assert module.main([*common, *narrow, "--t-end", "0.5", "--resume", str(warm), "--out", str(resumed)]) == 0
    assert module.main([*common, *narrow, "--t-end", "0.5", "--warm-start", str(first), "--out", str(whole)]) == 0
    history = (warm / "history_10.csv").read_text().splitlines()
    assert len(history) >= 3 and float(history[1].split(",")[0]) > start
    assert (resumed / "history_10.csv").read_text().splitlines() == (whole / "history_10.csv").read_text().splitlines()
    results = json.loads((warm / "results.json").read_text())
    assert results["st1_wall_per_time_10"] == pytest.approx(
        results["st1_wall_s_10"] / (results["st1_t_reached_10"] - start), rel=1e-9)
    capsys.readouterr()
    for bad, message in ((["--um", "0.2"], "other options"), (["--resume", str(first)], "exclude each other")):
        with pytest.raises(SystemExit):
            module.main([*common, *narrow, *bad, "--t-end", "0.1", "--warm-start", str(first),
                         "--out", str(tmp_path / "bad")])
        assert message in capsys.readouterr().err
    with pytest.raises(ValueError, match="FV's cells differ"):
        module.main([*common, "--sph", "h_over_dx=1.5", "--t-end", "0.1", "--warm-start", str(first),
                     "--out", str(tmp_path / "bad")])


@pytest.mark.parametrize("bad, message", [
    (["--fv", "overlap=0.04", "fringe=2"], "unknown option(s) ['fringe']"),
    (["--fv", "max_dt=0"], "max_dt=0 must be a finite number > 0"),
    (["--box", "0.3", "0.0", "0.4", "0.41"], "must hold the cylinder"),
    (["--sph", "h_over_dx=0.5"], "h_over_dx=0.5 is outside"),
    (["--fv-cell-over-dx", "0.7"], "a whole number of cells"),
])
def test_cylinder_channel_refuses_a_bad_scene_before_any_work(tmp_path, capsys, bad, message):
    """The scene of every run asked is declared (not built) before the first run starts, so a
    bad option names itself without an output directory appearing."""
    with pytest.raises(SystemExit):
        _script("cylinder_channel.py").main(["--resolutions", "10", "--t-end", "0.05", *bad,
                                             "--out", str(tmp_path / "run")])
    assert message in capsys.readouterr().err
    assert not (tmp_path / "run").exists()


def test_cylinder_fv_solid_quick(tmp_path):
    results = _run("cylinder_fv_solid.py", tmp_path, "--case", "2d1")
    assert results["fvsolid_st1_status_10"] == "reached t-end"
    # one time unit from rest: the inflow's ramp is over and the drag is that of a body in
    # the channel (the steady 2D-1 Cd of this grid is about 5.2)
    assert 3.0 < results["fvsolid_st1_cd_10"] < 8.0
    assert (tmp_path / "history_st1_10.csv").is_file()
    # the largest face speed: at least the inflow's centre speed, Um = 0.3, within the channel
    assert results["fvsolid_st1_fastest_u_10"] >= 0.3
    assert 0.0 <= results["fvsolid_st1_fastest_u_x_10"] <= 2.2
    assert results["fvsolid_outflow"] == {"sponge_length": 0.5, "sponge_rate": 30.0}


@pytest.mark.parametrize("upstream, downstream", [("all", "all"), ("two-way", "velocity")])
def test_cylinder_one_way_quick(tmp_path, upstream, downstream):
    results = _run("cylinder_one_way.py", tmp_path, "--upstream", upstream, "--downstream", downstream)
    assert (results["oneway_upstream"], results["oneway_downstream"]) == (upstream, downstream)
    assert results["oneway_st2_status_10"].startswith("reached t-end")
    assert results["oneway_st2_t_reached_10"] >= 0.05
    # 0.05 time units from rest: the SPH's drag has begun to rise with the inflow's ramp,
    # no particle has crossed an interface yet
    last = results["oneway_st2_windows_10"][-1]
    assert 0 < last["cd_mean"] < 1.0
    assert results["oneway_st2_sph_mass_drift_10"] < 1e-3
    assert (tmp_path / "history_st2_10.csv").is_file()


def test_cylinder_one_way_refuses_bad_input_before_any_work(tmp_path, capsys):
    for bad, message in ((["--upstream", "two-way", "--downstream", "two-way"], "both two-way"),
                         (["--box", "0.3", "0.0", "0.4", "0.41"], "box")):
        with pytest.raises(SystemExit):
            _script("cylinder_one_way.py").main([*bad, "--out", str(tmp_path / "run")])
        assert message in capsys.readouterr().err
    assert not (tmp_path / "run").exists()
