"""The deformation transfer behind warm starts."""

import numpy as np

from studio.assembly.simulate import simulate
from studio.assembly.warm import transfer
from studio.design.central import CentralDesign


def test_transfer_onto_the_same_model_is_the_identity():
    sim = simulate(CentralDesign(surface="hemisphere", points=((5.0, -15.0),), elements=30))
    guess = transfer(sim.solution, sim.model, sim.model)
    assert np.allclose(guess.positions, sim.solution.positions, atol=1e-9)
    assert np.allclose(guess.triads, sim.solution.triads, atol=1e-9)


def test_transfer_keeps_element_lengths_of_the_new_precursor():
    a = simulate(CentralDesign(surface="hemisphere", points=((5.0, -15.0),), elements=30))
    b = simulate(CentralDesign(surface="hemisphere", points=((5.5, -15.0),), elements=30))
    guess = transfer(a.solution, a.model, b.model)
    new_l0 = np.linalg.norm(np.diff(b.model.nodes, axis=0), axis=1)
    old_stretch = (np.linalg.norm(np.diff(a.solution.positions, axis=0), axis=1)
                   / np.linalg.norm(np.diff(a.model.nodes, axis=0), axis=1))
    got = np.linalg.norm(np.diff(guess.positions, axis=0), axis=1) / new_l0
    assert np.allclose(got, old_stretch, rtol=1e-9)  # no membrane strain is introduced
