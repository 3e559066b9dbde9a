"""The upward bias that picks the buckling side of a flat ribbon whose ends do
not rotate is part of the exported model (model_document), so an independent
FE code given our JSON buckles the same way instead of staying flat."""

import dataclasses

import numpy as np
import pytest

from studio.assembly.frame import model_document
from studio.assembly.simulate import simulate
from studio.design.central import CentralDesign
from studio.mechanics.solver import PathSolver, imperfection_load, solve


@pytest.fixture(scope="module")
def sinusoid():
    return simulate(CentralDesign(surface="sinusoid"))


def test_the_sinusoid_model_carries_its_upward_bias(sinusoid):
    doc = model_document(sinusoid.model, sinusoid.solution)
    imp = doc["imperfection"]
    f = np.array(imp["loads"])
    assert f.shape == (sinusoid.model.n_nodes, 6)
    assert imp["fade_out_at_load_factor"] == pytest.approx(0.05)
    assert f[:, 0].min() >= 0.0 and f[1:-1, 0].min() > 0.0  # upward (+X) on every free node
    assert np.all(f[:, 1:] == 0.0)
    supported = [s.node for s in sinusoid.model.supports]
    assert np.all(f[supported] == 0.0)  # nothing on the clamped ends
    # the document's bias is the one the solver applied
    ps = PathSolver(sinusoid.model)
    assert np.array_equal(ps.f_imp.reshape(-1, 6), f)


def test_the_hemisphere_model_carries_none():
    sim = simulate(CentralDesign(surface="hemisphere"))
    assert imperfection_load(sim.model) is None  # its rotated ends pick the side
    assert "imperfection" not in model_document(sim.model, sim.solution)


def test_a_model_with_the_stated_bias_solves_as_the_solver_does(sinusoid):
    doc = model_document(sinusoid.model, sinusoid.solution)
    imp = doc["imperfection"]
    stated = dataclasses.replace(sinusoid.model, bias=np.array(imp["loads"]),
                                 bias_end=imp["fade_out_at_load_factor"])
    s = solve(stated)
    assert "the model's imperfection load, removed by lam = 0.05" in s.path.measures
    assert np.array_equal(s.positions, sinusoid.solution.positions)


def test_a_stated_zero_bias_is_applied_as_stated(sinusoid):
    # no bias at all: the solver adds none of its own; the eigenmode recovery
    # is then what makes the flat compressed ribbon buckle
    m = dataclasses.replace(sinusoid.model, bias=np.zeros((sinusoid.model.n_nodes, 6)))
    assert imperfection_load(m) is None
    s = solve(m)
    assert not any("imperfection" in x for x in s.path.measures)
    assert "eigenmode perturbation towards +X" in s.path.measures


def test_a_retried_bias_is_exported_at_the_strength_that_was_used():
    # this curved 16-ribbon design dips below the substrate under the first
    # bias; the solver retries at 3x, and the document says so
    sim = simulate(CentralDesign(surface="sinusoid", points=((8.875, -20.463),), n_ribbons=16))
    assert sim.solution.path.imperfection == pytest.approx(3e-3)
    first = np.array(model_document(sim.model)["imperfection"]["loads"])
    used = np.array(model_document(sim.model, sim.solution)["imperfection"]["loads"])
    assert np.allclose(used, 3.0 * first, rtol=1e-12, atol=0.0) and used[1:-1, 0].min() > 0.0


def test_a_bias_of_the_wrong_shape_is_refused_in_one_line(sinusoid):
    m = dataclasses.replace(sinusoid.model, bias=np.zeros((3, 6)))
    with pytest.raises(ValueError, match=r"^bias must be finite and \(N, 6\)") as info:
        solve(m)
    assert "\n" not in str(info.value)
