"""CoupledSPH: two SPH domains coupled both ways, the finer one sub-cycled."""
from __future__ import annotations

import numpy as np
import pytest

from hybrid.cases.standing_wave import make_standing_wave_pair
from hybrid.protocol import FieldSample, Model, ParticleOutput
from hybrid.coupling.sph_sph import CoupledSPH
from hybrid.interfaces.bands import Interface, InterfaceBands
from hybrid.interfaces.geometry import Boundary
from hybrid.sph.model import SPHModel, SPHParameters
from hybrid.sph.neighbours import Box
from hybrid.sph.particles import ParticleKind, Particles

C0 = 15.0
RHO0 = 1.0
P0 = 0.3
FLOW = (1.0, 0.4)


class Uniform:
    def __init__(self, flow):
        self.flow = flow

    def sample(self, x, y, t):
        n = np.asarray(x).size
        return FieldSample(np.full(n, P0), np.full(n, self.flow[0]), np.full(n, self.flow[1]))


def make_half(n: int, lower: bool, flow=FLOW):
    """Particles on the doubly periodic unit square at spacing 1/n carrying the uniform flow;
    the interfaces keep the fluid in y in (0, 1/2) (``lower``) or (1/2, 1)."""
    dx = 1.0 / n
    coords = (np.arange(n) + 0.5) * dx
    x, y = (a.ravel() for a in np.meshgrid(coords, coords))
    rho = RHO0 + P0 / C0 ** 2
    particles = Particles.from_arrays(x=x, y=y, u=np.full(x.size, flow[0]), v=np.full(x.size, flow[1]),
                                      rho=np.full(x.size, rho), p=np.full(x.size, P0),
                                      m=np.full(x.size, rho * dx * dx))
    box = Box(0.0, 1.0, 0.0, 1.0, periodic_x=True, periodic_y=True)
    params = SPHParameters(dx=dx, c0=C0, velocity_scale=1.5, nu=1e-3, box=box)
    model = SPHModel(particles, params)
    if lower:
        # fluid above y = 0 (walk -x) and below y = 1/2 (walk +x)
        lines = [Boundary([(1.0, 0.0), (0.0, 0.0)]), Boundary([(0.0, 0.5), (1.0, 0.5)])]
    else:
        lines = [Boundary([(1.0, 0.5), (0.0, 0.5)]), Boundary([(0.0, 1.0), (1.0, 1.0)])]
    interfaces = [Interface(b, Uniform(flow), params.radius, manage_filling=False) for b in lines]
    bands = InterfaceBands(model, interfaces)
    return model, bands


def fluid_mass(*models):
    return sum(float(np.sum(m.particles.m[m.particles.kind == ParticleKind.FLUID])) for m in models)


def fluid_deviation(model, flow):
    pa = model.particles
    fluid = pa.kind == ParticleKind.FLUID
    return max(np.abs(pa.u[fluid] - flow[0]).max(), np.abs(pa.v[fluid] - flow[1]).max(),
               np.abs(pa.p[fluid] - P0).max())


@pytest.mark.parametrize("fine_n, flow_v", [(20, FLOW[1]), (40, 0.0)])
def test_uniform_flow_stays_uniform_and_fluid_mass_is_conserved(fine_n, flow_v):
    flow = (FLOW[0], flow_v)
    coarse, coarse_bands = make_half(20, lower=True, flow=flow)
    fine, fine_bands = make_half(fine_n, lower=False, flow=flow)
    coupled = CoupledSPH(coarse, fine, coarse_bands, fine_bands)
    assert isinstance(coupled, Model)
    mass = fluid_mass(coarse, fine)
    crossings = 0
    while coupled.time < 0.1:
        coupled.step(coupled.stable_dt())
        # the band values now come from the other domain, not from Uniform
        assert coarse_bands.interfaces[0].source is coupled.fine_solution
        assert fluid_deviation(coarse, flow) < 1e-10 and fluid_deviation(fine, flow) < 1e-10
        assert fluid_mass(coarse, fine) == pytest.approx(mass, rel=1e-13)
        crossings = sum(r.to_fluid + r.to_ghost for r in coarse_bands.records + fine_bands.records)
    assert coupled.last_substeps == fine_n // 20
    assert fine.time == coarse.time == coupled.time
    assert (crossings > 0) == (flow_v != 0.0)


def test_fine_domain_sub_cycles_with_the_coarse_field_interpolated_in_time():
    coarse, coarse_bands = make_half(20, lower=True)
    fine, fine_bands = make_half(40, lower=False)
    coupled = CoupledSPH(coarse, fine, coarse_bands, fine_bands)
    dt = coupled.stable_dt()
    fine.stable_dt()  # evaluated (and kept) before the spy: only the sub-cycle samples now
    seen = []
    original = coupled.coarse_solution.sample

    def spy(x, y, t):
        seen.append((t, coupled.coarse_solution.times))
        return original(x, y, t)

    coupled.coarse_solution.sample = spy
    coupled.step(dt)
    assert coupled.last_substeps == 2
    stage_times = sorted({t for t, _ in seen})
    # RK4 stages of two sub-steps of dt/2, each level pair bracketing them
    np.testing.assert_allclose(stage_times, [0, dt / 4, dt / 2, 3 * dt / 4, dt], atol=1e-15)
    assert all(levels == (0.0, dt) for _, levels in seen)
    assert fine.step_count == 2 and coarse.step_count == 1
    assert coupled.fine_solution.times == (0.0, dt)


def test_outputs_parameters_and_diagnostics_cover_both_domains():
    coarse, coarse_bands = make_half(20, lower=True)
    fine, fine_bands = make_half(20, lower=False)
    coupled = CoupledSPH(coarse, fine, coarse_bands, fine_bands, names=("low", "high"))
    coupled.step(coupled.stable_dt())
    outputs = coupled.output_fields()
    assert set(outputs) == {"low", "high"} and all(isinstance(o, ParticleOutput) for o in outputs.values())
    diagnostics = coupled.diagnostics()
    assert diagnostics["kinetic_energy"] == pytest.approx(
        diagnostics["low.kinetic_energy"] + diagnostics["high.kinetic_energy"], rel=1e-14)
    assert diagnostics["mass"] == pytest.approx(fluid_mass(coarse, fine), rel=1e-14)
    parameters = coupled.parameters()
    assert parameters["low"]["dx"] == coarse.params.dx and len(parameters["high_interfaces"]) == 2
    import json

    json.dumps(parameters)


def test_bad_construction_raises_value_error():
    coarse, coarse_bands = make_half(20, lower=True)
    fine, fine_bands = make_half(20, lower=False)
    with pytest.raises(ValueError, match="two different"):
        CoupledSPH(coarse, coarse, coarse_bands, coarse_bands)
    with pytest.raises(ValueError, match="not attached"):
        CoupledSPH(coarse, fine, fine_bands, coarse_bands)
    with pytest.raises(ValueError, match="coarse_interfaces has index 5"):
        CoupledSPH(coarse, fine, coarse_bands, fine_bands, coarse_interfaces=[5])
    fine.time = 1.0
    with pytest.raises(ValueError, match="different times"):
        CoupledSPH(coarse, fine, coarse_bands, fine_bands)
    fine.time = 0.0
    coupled = CoupledSPH(coarse, fine, coarse_bands, fine_bands, max_substeps=1)
    with pytest.raises(ValueError, match="max_substeps"):
        coupled.step(3 * coupled.stable_dt())
    with pytest.raises(ValueError, match="dt="):
        coupled.step(-1.0)


def _run_pair_and_band_counts(t_end, resolution=25, **options):
    pair = make_standing_wave_pair(resolution, resolution, 1500.0, manage_filling=False, **options)
    coupled = pair.coupled
    while coupled.time < t_end:
        coupled.step(coupled.stable_dt())
    records = pair.upper.bands.records + pair.lower.bands.records
    for record in records:
        assert record.seeded == 0 and record.removed == 0
    return pair, records


def test_standing_wave_bands_hold_their_counts_without_seeding():
    # the validation set-up over one wave period: the coupling must not make particles
    # migrate across the interface line
    pair, records = _run_pair_and_band_counts(2.5)
    threshold = pair.upper.bands.interfaces[0].fill_threshold
    for record in records:
        counts = np.array(record.counts_after)
        assert np.abs(counts - record.initial_count).max() <= threshold * record.initial_count


def test_standing_wave_band_counts_oscillate_without_drift_when_particles_cross():
    # a larger wave and a higher interface, so that particles do cross the line: the counts
    # swing with the wave (by about 4 % of N0 = 250 here) but come back after a period
    pair, records = _run_pair_and_band_counts(2.5, resolution=50, interface_level=-0.1, amplitude=0.03)
    threshold = pair.upper.bands.interfaces[0].fill_threshold
    crossings = 0
    for record in records:
        counts = np.array(record.counts_after)
        assert abs(counts.mean() - record.initial_count) <= threshold * record.initial_count
        assert abs(counts[-1] - record.initial_count) <= threshold * record.initial_count
        crossings += record.to_fluid + record.to_ghost
    assert crossings > 0


def test_restart_continues_bit_for_bit():
    def build():
        return make_standing_wave_pair(20, 40, 1500.0, settle_time=0.0).coupled

    whole = build()
    for _ in range(6):
        whole.step(whole.stable_dt())
    first = build()
    for _ in range(3):
        first.step(first.stable_dt())
    saved = {k: v.copy() for k, v in first.state_arrays().items()}
    resumed = build()
    resumed.load_state(saved, first.time, first.step_count)
    for _ in range(3):
        resumed.step(resumed.stable_dt())
    assert resumed.time == whole.time and resumed.step_count == whole.step_count == 6
    assert whole.last_substeps == 2
    # the ghosts reused held MLS fits (refit_shift), which the restart must not change
    assert whole.coarse_solution.fit_reuses > 0 and whole.fine_solution.fit_reuses > 0
    a, b = whole.state_arrays(), resumed.state_arrays()
    assert set(a) == set(b)
    for key in a:
        assert a[key].tobytes() == b[key].tobytes(), key
